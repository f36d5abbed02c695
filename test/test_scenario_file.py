"""Scenario files: one declared schema (types, bounds, unknown keys refused), plain names, and the
CLI's one-line error for each malformed file."""

import pytest

from mav_replan_ros.cli.main import main
from mav_replan_ros.core.errors import InputError
from mav_replan_ros.ros.launch.scenario import FaultSpec, GraphScenario


@pytest.mark.parametrize(
    "text, message",
    [
        ("fault: 5\n", "'fault' must be a mapping"),
        ("fault: {eta: 0.3}\n", "missing key 'fault.t_fail_s'"),
        ("fault: {t_fail_s: 20, eta: 0.3, when: now}\n", "unknown key 'fault.when'"),
        ("fault: {t_fail_s: 20, eta: 1.5}\n", "'fault.eta' must be <= 1"),
        ("real_time_factor: fast\n", "'real_time_factor' must be a number"),
        ("real_time_factor: .inf\n", "'real_time_factor' must be a finite number"),
        ("seed: abc\n", "'seed' must be an integer"),
        ("sample_rate_hz: 0\n", "'sample_rate_hz' must be >= 1"),
        ("name: ../x\n", "must be a plain name"),
        ("name: a/b\n", "must be a plain name"),
        ("warm_start: oracle\n", "'warm_start' must be one of"),
        ("drag_scale: true\n", "'drag_scale' must be a number"),
        ("refine_after: 3\n", "unknown key 'refine_after'"),
    ],
)
def test_malformed_scenarios_are_one_line_errors(tmp_path, capsys, text, message):
    f = tmp_path / "s.yaml"
    f.write_text(text)
    with pytest.raises(InputError) as exc:
        GraphScenario.load(f)
    assert message in str(exc.value) and str(exc.value).startswith(f"scenario {f}: ")
    rc = main(["launch", "--scenario", str(f), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2 and message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()  # refused before any node starts or file is written


def test_the_shipped_scenarios_load_as_written(tmp_path):
    assert GraphScenario.load("case2").fault == FaultSpec(36.78, 0.2412)
    assert GraphScenario.load("nofault").fault is None and GraphScenario.load("nofault").eta == 1.0
    f = tmp_path / "s.yaml"
    f.write_text("name: short\n")  # no fault key: a fault-free flight, every other key defaulted
    sc = GraphScenario.load(f)
    assert sc.t_fail_s is None and sc.real_time_factor == GraphScenario().real_time_factor
