"""Reader of AeroDyn's AirfoilInfo polar files (v1.01, as shipped with the NREL 5-MW deck).

An AirfoilInfo file holds `NumTabs` tables; each table gives `Re` (in millions), optional
unsteady-aerodynamics coefficients, then `NumAlf` rows of alpha (deg), Cl, Cd and optionally
Cm (AeroDyn v15 user's guide, "Airfoil data input file"; Jonkman et al. 2009,
NREL/TP-500-38060, section 2 for the 5-MW polars). The reader converts alpha to radians,
Re to its plain value, and checks that alpha increases. A malformed or truncated file raises
`InputError` naming the file and the line.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from windtwin.errors import InputError
from windtwin.turbine.fastfile import FastFile
from windtwin.turbine.model import Airfoil, Polar


def read_airfoilinfo(path: str | Path, name: str | None = None) -> Airfoil:
    """Read an AirfoilInfo file into an `Airfoil` named `name` (default: the file's stem)."""
    fast = FastFile(path, header_lines=0, field="airfoil file")
    n_tables = fast.int("NumTabs")
    if n_tables < 1:
        raise InputError("NumTabs", n_tables, "at least 1 table", where=fast.where(fast.cursor - 1))
    polars = []
    for _ in range(n_tables):
        re_millions = fast.float("Re")
        ua = _ua_constants(fast)
        rows, first = fast.table("NumAlf", 3)
        alpha = np.radians(rows[:, 0])
        steps = np.diff(alpha)
        if np.any(steps <= 0):
            bad = int(np.argmax(steps <= 0)) + 1
            raise InputError("alpha", float(rows[bad, 0]), "angles of attack strictly increasing",
                             where=fast.where(first + bad))
        cm = rows[:, 3] if rows.shape[1] > 3 else np.zeros_like(alpha)
        polars.append(Polar(alpha=alpha, cl=rows[:, 1].copy(), cd=rows[:, 2].copy(),
                            cm=cm.copy(), re=re_millions * 1e6, **ua))
    header = next((line.lstrip("! ").strip() for line in fast.lines[1:4]
                   if line.startswith("!") and "---" not in line), "")
    return Airfoil(name=name or Path(path).stem, polars=polars,
                   source=f"AirfoilInfo file {Path(path).name}: {header}"[:300])


def _ua_constants(fast: FastFile) -> dict:
    """The table's alpha0 (to rad), C_nalpha and Cd0 when its InclUAdata is True, all three are
    numbers (a "Default" leaves them to AeroDyn's own fit: not read) and C_nalpha > 0 (the
    deck's cylinders give 0: no lift to model); the cursor is kept."""
    start = fast.cursor
    end = fast.find("NumAlf", start)
    fast.cursor = start
    found = fast.find("InclUAdata", start, required=False)
    constants = {}
    if found is not None and found < end and fast.bool("InclUAdata", start):
        raw = {key: fast.raw(key, start)[0] for key in ("alpha0", "C_nalpha", "Cd0")}
        try:
            values = {key: float(token) for key, token in raw.items()}
        except ValueError:
            values = None
        if values is not None and all(np.isfinite(v) for v in values.values()) and values["C_nalpha"] > 0:
            constants = {"ua_alpha0": float(np.radians(values["alpha0"])), "ua_cn_alpha": values["C_nalpha"],
                         "ua_cd0": values["Cd0"]}
    fast.cursor = start
    return constants
