"""The typed run configuration: one loader, relative paths, checks, the farm, the namespace rule."""

import dataclasses
import shutil
from pathlib import Path

import pytest
import yaml

from windtwin.bag.reader import payload_digest
from windtwin.cosim.config import RunConfig, load_config, ros_namespace
from windtwin.errors import InputError
from windtwin.turbine.turbinefile import PRESET_DIR

REPO = Path(__file__).resolve().parents[1]


def write(path: Path, data) -> Path:
    path.write_text(yaml.safe_dump(data) if not isinstance(data, str) else data)
    return path


# -- one loader: a file, a mapping, None, a RunConfig -------------------------------------------
def test_file_mapping_and_none_load_the_same_configuration(tmp_path):
    data = {"duration_s": 5, "rate_hz": 50, "wind": {"type": "steady", "speed": 8.0},
            "controller": {"type": "static", "pitch_deg": 1}}
    from_file = load_config(write(tmp_path / "run.yaml", data))
    from_mapping = load_config(data)
    assert from_file == from_mapping
    assert from_file.wind.type == "steady" and from_file.wind.get("speed") == 8.0
    assert from_file.controller.pitch_deg == 1.0 and isinstance(from_file.rate_hz, float)
    assert from_file.n_steps == 250 and from_file.step_ns == 20_000_000
    assert load_config(None) == load_config({}) == RunConfig()
    assert load_config(from_file) is from_file
    with pytest.raises(dataclasses.FrozenInstanceError):
        from_file.duration_s = 1.0


def test_a_mapping_is_laid_over_the_defaults_by_type():
    same_type = load_config({"wind": {"speed": 9.0}})
    assert same_type.wind.type == "ntm" and same_type.wind.get("seed") == 1 and same_type.wind.get("speed") == 9.0
    other_type = load_config({"wind": {"type": "steady", "speed": 9.0}})
    assert other_type.wind.to_dict() == {"type": "steady", "speed": 9.0}  # no ntm key leaks in


def test_the_example_configs_load_and_name_bags_beside_the_repo():
    for path in sorted((REPO / "configs").glob("*.yaml")):
        config = load_config(path)
        assert config.outputs.bag is None or Path(config.outputs.bag).parent == REPO / "bags", path


def test_command_line_overrides_go_through_the_loader(tmp_path):
    farm = write(tmp_path / "farm.yaml", {"namespace": "/solo", "turbines": [{"namespace": "/a"}, {}]})
    config = load_config(farm, duration_s=3.0)
    assert [t.namespace for t in config.farm()] == ["/a", "/wt2"]
    assert {t.duration_s for t in config.farm()} == {3.0}
    assert [t.namespace for t in load_config(farm, turbines=3).farm()] == ["/wt1", "/wt2", "/wt3"]
    assert load_config(None, namespace="solo/").farm()[0].namespace == "/solo"
    for kwargs, flag in (({"duration_s": -1.0}, "--duration"), ({"namespace": "/1x"}, "--namespace"),
                         ({"turbines": 0}, "--turbines")):
        with pytest.raises(InputError) as info:
            load_config(farm, **kwargs)
        assert info.value.field == flag


# -- relative paths resolve against the file that names them ---------------------------------
def _config_beside_a_turbine(folder: Path) -> Path:
    folder.mkdir()
    shutil.copy(PRESET_DIR / "paper.yaml", folder / "my_turbine.yaml")
    return write(folder / "run.yaml", {
        "turbine": "my_turbine.yaml", "duration_s": 0.3,
        "wind": {"type": "steady", "speed": 8.0},
        "controller": {"type": "fixed", "pitch_deg": 0.0, "generator_torque": 0.0},
        "initial": {"trim": False},
        "outputs": {"bag": "out/run.mcap", "plots": None},
        "turbines": [{"namespace": "/a"}, {"namespace": "/b", "turbine": "../elsewhere/other.yaml"}],
    })


def test_relative_paths_resolve_against_the_config_file_not_the_working_directory(tmp_path, monkeypatch):
    path = _config_beside_a_turbine(tmp_path / "runs")
    monkeypatch.chdir(tmp_path)
    config = load_config("runs/run.yaml")
    here = (tmp_path / "runs").resolve()
    assert config.turbine == str(here / "my_turbine.yaml")
    assert config.outputs.bag == str(here / "out" / "run.mcap")
    assert config.farm()[1].turbine == str((tmp_path / "elsewhere" / "other.yaml").resolve())
    assert load_config({"turbine": "my_turbine.yaml"}).turbine == "my_turbine.yaml"  # a mapping: as given
    assert load_config({"turbine": "paper"}).turbine == "paper"  # a preset is a name, not a path
    wind = write(tmp_path / "runs" / "wind.yaml", {"wind": {"type": "file", "path": "u.csv"},
                                                   "controller": {"type": "discon", "library": "lib/x.so"}})
    config = load_config(wind)
    assert config.wind.get("path") == str(here / "u.csv") and config.controller.library == str(here / "lib/x.so")
    assert config.controller.infile is None


def test_simulate_reads_the_turbine_beside_its_config(tmp_path, monkeypatch):
    from windtwin.cli import main

    path = _config_beside_a_turbine(tmp_path / "runs")
    text = path.read_text().split("turbines:")[0]  # simulate runs one turbine
    path.write_text(text)
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", "--config", "runs/run.yaml", "--quiet"]) == 0
    bag = tmp_path / "runs" / "out" / "run.mcap"
    assert bag.is_file()
    # the copy of the paper preset beside the config gives the preset's very payloads
    reference = tmp_path / "reference.mcap"
    data = yaml.safe_load(text)
    data["turbine"] = "paper"
    assert main(["simulate", "--config", str(write(tmp_path / "ref.yaml", data)), "--out", str(reference),
                 "--quiet"]) == 0
    topics = [f"/wt1/{t}" for t in ("aero/loads", "rotor/state", "drivetrain/state")]
    assert payload_digest(bag, topics=topics) == payload_digest(reference, topics=topics)


def test_the_bring_up_planner_resolves_paths_and_records_to_outputs_bag(tmp_path, monkeypatch):
    from windtwin_ros.bringup import plan_turbines

    path = _config_beside_a_turbine(tmp_path / "runs")
    monkeypatch.chdir(tmp_path)
    here = (tmp_path / "runs").resolve()
    plan = plan_turbines("runs/run.yaml")
    assert plan.namespaces == ["/a", "/b"]
    assert plan.turbines[0].turbine == str(here / "my_turbine.yaml")
    assert plan.record == str(here / "out" / "run.mcap")  # outputs.bag makes `up` record
    assert plan_turbines("runs/run.yaml", record="mine.mcap").record == "mine.mcap"  # --record wins
    assert plan_turbines({"duration_s": 1.0}).record is None  # nothing to record
    (here / "out").mkdir()
    (here / "out" / "run.mcap").write_bytes(b"")
    with pytest.raises(InputError, match="outputs.bag"):
        plan_turbines(path)
    assert plan_turbines(path, overwrite=True).record == str(here / "out" / "run.mcap")


def test_a_node_gets_the_configuration_through_ros_parameters_unchanged(tmp_path):
    from windtwin_ros.params import flatten, node_parameters, unflatten

    config = load_config(_config_beside_a_turbine(tmp_path / "runs"))
    for turbine in [config, *config.farm()]:
        flat = {k: v for k, v in node_parameters(turbine, "aero").items() if k.startswith("config.")}
        assert RunConfig.from_dict(unflatten(flat)) == turbine
        assert unflatten(flatten(turbine.to_dict())) == turbine.to_dict()
    toy = load_config({"toy": {"nan_at_s": 0.3}}, extensions=("toy",))
    assert toy.extensions["toy"]["nan_at_s"] == 0.3
    assert RunConfig.from_dict(unflatten(flatten(toy.to_dict())), extensions=("toy",)) == toy


# -- unknown keys and wrong types: InputError naming the dotted key, value, expected, file ----
@pytest.mark.parametrize("data, key, value", [
    ({"duraton_s": 5}, "duraton_s", 5),
    ({"initial": {"trimm": True}}, "initial.trimm", True),
    ({"outputs": {"bags": "x.mcap"}}, "outputs.bags", "x.mcap"),
    ({"wind": {"type": "steady", "speed": 8, "seed": 2}}, "wind.seed", 2),
    ({"controller": {"type": "static", "generator_torque": 1.0}}, "controller.generator_torque", 1.0),
    ({"controller": {"type": "baseline", "pitch_deg": 2}}, "controller.pitch_deg", 2),
    ({"turbines": [{"windd": {}}]}, "turbines[1].windd", {}),
    ({"toy": {"nan_at_s": 1}}, "toy", {"nan_at_s": 1}),  # only a twin factory that declares it
])
def test_unknown_keys_name_the_dotted_key_and_the_file(tmp_path, data, key, value):
    path = write(tmp_path / "run.yaml", data)
    with pytest.raises(InputError) as info:
        load_config(path)
    assert (info.value.field, info.value.value, info.value.where) == (key, value, str(path))
    assert info.value.expected
    assert str(info.value).startswith(f"{path}: {key} = ")


@pytest.mark.parametrize("data, key", [
    ({"elements": "three"}, "elements"),
    ({"elements": 3.0}, "elements"),
    ({"rate_hz": "100"}, "rate_hz"),
    ({"rate_hz": 7}, "rate_hz"),
    ({"duration_s": True}, "duration_s"),
    ({"namespace": 5}, "namespace"),
    ({"turbine": 5}, "turbine"),
    ({"wind": "ntm"}, "wind"),
    ({"wind": {"speed": "fast"}}, "wind.speed"),
    ({"wind": {"type": "gale"}}, "wind.type"),
    ({"controller": {"type": "static", "pitch_deg": "x"}}, "controller.pitch_deg"),
    ({"controller": {"type": "fixed", "generator_torque": -1.0}}, "controller.generator_torque"),
    ({"initial": {"trim": "yes"}}, "initial.trim"),
    ({"outputs": {"plots": 3}}, "outputs.plots"),
    ({"turbines": 0}, "turbines"),
    ({"turbines": [{"namespace": "/a"}, {"namespace": "a/"}]}, "turbines"),
    ({"turbines": [{"rate_hz": 50}, {}]}, "turbines"),
    ({"turbines": [{"turbines": 2}]}, "turbines[1].turbines"),
])
def test_wrong_types_and_values_name_the_key_and_the_file(tmp_path, data, key):
    path = write(tmp_path / "run.yaml", data)
    with pytest.raises(InputError) as info:
        load_config(path)
    assert info.value.field == key and info.value.where == str(path) and info.value.expected


# -- one namespace rule -------------------------------------------------------------------------
ACCEPTED = {"/wt1": "/wt1", "wt1": "/wt1", "/wt1/": "/wt1", " /farm/wt2 ": "/farm/wt2", "/_x": "/_x",
            "/": "/", "": "/"}
REJECTED = ["/1wt", "/wt-1", "/wt 1", "/wté", "/a//b"]


def test_one_namespace_rule_for_the_configuration_and_the_ros_tools():
    from rclpy.validate_namespace import validate_namespace

    from windtwin_ros import topics

    for given, canonical in ACCEPTED.items():
        assert ros_namespace(given) == canonical
        assert load_config({"namespace": given}).namespace == canonical
        assert topics.option_namespace(given) == canonical
        validate_namespace(canonical)  # rmw's own rule accepts it
    for bad in REJECTED:
        with pytest.raises(InputError, match="^namespace"):
            load_config({"namespace": bad})
        with pytest.raises(InputError, match="^--namespace"):
            topics.option_namespace(bad)
        with pytest.raises(Exception):
            validate_namespace("/" + bad.strip().strip("/"))
    assert topics.option_namespace(None) == topics.DEFAULT_NAMESPACE


def test_a_new_key_is_one_field_with_its_check():
    from windtwin.cosim.config import Section, setting
    from windtwin.cosim.config.fields import Source, flag

    @dataclasses.dataclass(frozen=True)
    class Aero(Section):  # the shape of the coming `aero:` section
        dynamic_inflow: bool = setting(False, flag)

    source = Source("run.yaml")
    assert Aero.from_dict({"dynamic_inflow": True}, "aero", source) == Aero(True)
    assert Aero.from_dict({}, "aero", source).to_dict() == {"dynamic_inflow": False}
    for data, key in (({"dynamic_inflow": "yes"}, "aero.dynamic_inflow"), ({"dynamic_inflw": True}, "aero.dynamic_inflw")):
        with pytest.raises(InputError) as info:
            Aero.from_dict(data, "aero", source)
        assert info.value.field == key and info.value.where == "run.yaml"
