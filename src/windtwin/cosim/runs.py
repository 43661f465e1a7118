"""Offline runs of the twin: `simulate` to MCAP, and the bag's time series for plots.

`simulate(config, bag_path)` couples the subsystems with the offline master and records
every topic the ROS twin publishes (same names, types, stamps and CDR bytes), plus /clock and
a `diagnostics` message once per simulated second with the energy residual of each bond.
`bag_series(path)` reads any windtwin bag, offline or recorded live, back into arrays.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from windtwin import collector
from windtwin.cosim.diagnostics import ERROR, OK, diagnostics_payload, status
from windtwin.cosim.master import Master, RunResult
from windtwin.cosim.wiring import DIAGNOSTIC_ARRAY, DIAGNOSTICS_TOPIC, TOWER_TOP_ENTRIES, tip_entries, tower_top_entry
from windtwin.errors import RecordingError

WIND, AERO, ROTOR = "wind/inflow", "aero/loads", "rotor/state"
DRIVETRAIN, TOWER, CONTROL = "drivetrain/state", "tower/state", "control/command"


def master_diagnostics(stamp_ns: int, namespace: str, audits: dict, steps: int, level: int = OK,
                       message: str = "running") -> bytes:
    """The offline master's diagnostics: steps done and the energy residual of each bond."""
    values = {"steps": steps}
    for name, audit in audits.items():
        values[f"energy_residual_j/{name}"] = repr(float(audit.energy_residual))
    return diagnostics_payload(stamp_ns, [status(f"{namespace.rstrip('/')}/master", level, message, values)])


class EpochWriter:
    """A bag writer whose log and publish times start at `epoch_ns` (the run configuration's
    `outputs.start_epoch`); the header stamps in the payloads stay simulated time."""

    def __init__(self, writer, epoch_ns: int):
        self.writer, self.epoch_ns = writer, int(epoch_ns)

    def write(self, topic: str, payload: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        publish = log_time_ns if publish_time_ns is None else publish_time_ns
        self.writer.write(topic, payload, log_time_ns + self.epoch_ns, publish + self.epoch_ns)

    def __getattr__(self, name):
        return getattr(self.writer, name)


def simulate(config, bag_path: str | Path | None, progress=None, keep_history: bool = True,
             overwrite: bool = False):
    """Run the offline twin of one turbine for the configured duration (the bag written if
    bag_path is given); returns (RunResult, Twin). See `simulate_farm` for several."""
    return simulate_farm(config, bag_path, progress, keep_history, overwrite)[0]


def simulate_farm(config, bag_path: str | Path | None, progress=None,
                  keep_history: bool = True, overwrite: bool = False) -> list[tuple[RunResult, object]]:
    """Run every turbine of the configuration (`turbines:`, or the one) offline, stamp by stamp,
    into one bag: the same topics, bytes and diagnostics as the live twin. Plans come from the
    plan cache (`windtwin.cosim.plan.cached_plan`), so a farm of like turbines plans once.
    An existing bag is replaced only with `overwrite`; log times start at `outputs.start_epoch`.
    Returns [(RunResult, Twin)] per turbine; a turbine that stops leaves the others running."""
    from windtwin.cosim.config import load_config
    from windtwin.cosim.master import run_farm
    from windtwin.cosim.plan import cached_plan

    config = load_config(config)
    twins = [cached_plan(cfg).twin() for cfg in config.farm()]
    masters = [Master(twin) for twin in twins]
    writer = None
    if bag_path is not None:
        from windtwin.bag.writer import BagWriter

        Path(bag_path).parent.mkdir(parents=True, exist_ok=True)
        writer = BagWriter(str(bag_path), overwrite=overwrite)
        if config.outputs.start_epoch:
            writer = EpochWriter(writer, config.outputs.start_epoch)
    first = twins[0]
    steps_per_s = max(1, round(1e9 / first.step_ns))

    def on_step(i: int, k: int, audits: dict) -> None:
        if progress is not None and i == 0:
            progress(k, first.n_steps)
        if writer is not None and k > 0 and k % steps_per_s == 0:
            twin = twins[i]
            writer.write(masters[i].topic(DIAGNOSTICS_TOPIC),
                         master_diagnostics(k * twin.step_ns, twin.namespace, audits, k), k * twin.step_ns)

    results: list[RunResult] = []
    try:
        if writer is not None:
            for master in masters:
                writer.add_topic(master.topic(DIAGNOSTICS_TOPIC), DIAGNOSTIC_ARRAY)
        collector.release()  # the run begins: its objects are built (windtwin.collector)
        results = run_farm(masters, first.n_steps, writer, on_step, keep_history)
        for master, twin, result in zip(masters, twins, results):
            if writer is not None and result.stopped is not None and writer.failure is None:
                stamp = result.steps * twin.step_ns
                try:
                    writer.write(master.topic(DIAGNOSTICS_TOPIC),
                                 master_diagnostics(stamp, twin.namespace, result.audits, result.steps, ERROR,
                                                    str(result.stopped)), stamp)
                except RecordingError as exc:  # the last diagnostics did not fit either
                    result.stopped = exc
        if writer is not None and writer.failure is None:
            try:
                writer.close()
            except RecordingError as exc:
                for result in results:
                    result.stopped = result.stopped or exc
    finally:
        if writer is not None and not writer.closed:
            writer.close()
    return list(zip(results, twins))


# -- reading a bag back ---------------------------------------------------------------------
def bag_series(path: str | Path, namespace: str | None = None) -> dict[str, np.ndarray]:
    """Time series of the contract topics in a windtwin bag (offline or recorded live)."""
    from windtwin.bag.cdr import decode, stamp_ns
    from windtwin.bag.reader import read_messages

    rows: dict[str, list] = {}
    epoch = None  # log time of simulated time 0 (a bag's start epoch, outputs.start_epoch)
    for topic, type_name, log_time, payload in read_messages(str(path)):
        ns, _, rel = topic.lstrip("/").partition("/")
        if namespace is not None and ns != namespace.strip("/"):
            continue
        if rel not in (WIND, AERO, ROTOR, DRIVETRAIN, TOWER, CONTROL, DIAGNOSTICS_TOPIC):
            continue
        msg = decode(type_name, payload)
        if epoch is None and rel != DIAGNOSTICS_TOPIC:
            epoch = log_time - stamp_ns(msg["header"]["stamp"])
        rows.setdefault(rel, []).append((log_time - (epoch or 0), msg))
    out: dict[str, np.ndarray] = {}

    def js(rel, name, field):
        t, v = [], []
        for stamp, msg in rows.get(rel, []):
            if name in msg["name"]:
                t.append(stamp * 1e-9)
                v.append(msg[field][list(msg["name"]).index(name)])
        return np.array(t), np.array(v, dtype=float)

    if WIND in rows:
        out["t_wind"] = np.array([s * 1e-9 for s, _ in rows[WIND]])
        out["wind_speed"] = np.array([m["vector"]["x"] for _, m in rows[WIND]])
    out["t_rotor_speed"], out["rotor_speed"] = js(DRIVETRAIN, "rotor", "velocity")
    out["t_generator_speed"], out["generator_speed"] = js(DRIVETRAIN, "generator", "velocity")
    out["t_lss_torque"], out["lss_torque"] = js(DRIVETRAIN, "rotor", "effort")
    out["t_pitch"], out["pitch"] = js(CONTROL, "pitch", "position")
    out["t_generator_torque"], out["generator_torque"] = js(CONTROL, "generator_torque", "effort")
    out["t_power"], out["electrical_power"] = js(CONTROL, "electrical_power", "effort")
    names = {rel: set(rows[rel][0][1]["name"]) for rel in (TOWER, ROTOR) if rel in rows}
    # the tower top and the blade tips: the modal structure's OpenFAST channels (TTDspFA, OoPDefl
    # at the tip), else the chain's (its first mode's top, the outer element of each blade)
    top = tower_top_entry(names.get(TOWER, ())) or TOWER_TOP_ENTRIES[-1]
    out["t_tower"], out["tower_top_fa"] = js(TOWER, top, "position")
    if ROTOR in rows:
        tips = list(tip_entries(names[ROTOR]).values())
        series = [js(ROTOR, name, "position") for name in tips]
        out["t_tip"] = series[0][0] if series else np.array([])
        out["blade_tip_flap"] = np.mean([v for _, v in series], axis=0) if series else np.array([])
    if DIAGNOSTICS_TOPIC in rows:
        t, e = [], []
        for stamp, msg in rows[DIAGNOSTICS_TOPIC]:
            total = 0.0
            found = False
            for status in msg["status"]:
                for kv in status["values"]:
                    if kv["key"].startswith("energy_residual_j/"):
                        total += float(kv["value"])
                        found = True
            if found:
                t.append(stamp * 1e-9)
                e.append(total)
        out["t_residual"], out["energy_residual"] = np.array(t), np.array(e)
    return out
