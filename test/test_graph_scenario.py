"""The graph's scenarios and messages (no DDS): dispersions, fault profiles and the compute scale in
the scenario schema, the default scenario, the injection and plan messages' fields."""

import math
from pathlib import Path

import pytest

from mav_replan_ros.core.errors import InputError
from mav_replan_ros.core.flight.faults import FaultProfile
from mav_replan_ros.ros.launch.parameters import node_parameters
from mav_replan_ros.ros.launch.scenario import DEFAULT_SCENARIO, GraphScenario


@pytest.mark.parametrize(
    "text, message",
    [
        ("dispersions: nowhere.yaml\n", "dispersion file not found: nowhere.yaml"),
        ("fault: {t_fail_s: 20, eta: 0.3, profile: progressive}\n", "duration_s is given for a progressive fault"),
        (
            "fault: {t_fail_s: 20, eta: 0.3, profile: double, t_second_s: 10, eta_second: 0.1}\n",
            "t_second_s must be after t_fail_s",
        ),
        ("fault: {t_fail_s: 20, eta: 0.3, profile: sudden}\n", "'fault.profile' must be one of"),
        ("fault: {t_fail_s: 20, eta: 0.3, stage: 3}\n", "'fault.stage' must be <= 2"),
        ("refine_after_s: 15\n", "unknown key 'refine_after_s'"),
    ],
)
def test_malformed_dispersions_and_profiles_are_one_line_errors(tmp_path, text, message):
    f = tmp_path / "s.yaml"
    f.write_text(text)
    with pytest.raises(InputError, match="^scenario ") as exc:
        GraphScenario.load(f)
    assert message in str(exc.value)


def test_a_compute_scale_below_the_real_time_factor_is_a_one_line_error():
    """At rtf 20 a replan already takes 20 x its compute time in sim seconds: K = 10 cannot be
    flown, K = 30 is handed to the replanner, 0 is off."""
    sc = GraphScenario.load("case2")
    with pytest.raises(InputError, match="compute scale 10 is below the real-time factor 20"):
        sc.with_changes(compute_scale=10.0)
    with pytest.raises(InputError, match="compute scale must be a number in"):
        sc.with_changes(compute_scale=math.nan)
    assert node_parameters(sc.with_changes(compute_scale=30.0), Path("x.mcap"))["replanner"]["compute_scale"] == 30.0
    assert node_parameters(sc, Path("x.mcap"))["replanner"]["compute_scale"] == 0.0
    assert sc.with_changes(compute_scale=10.0, real_time_factor=10.0).compute_scale == 10.0


def test_profiles_and_dispersion_files_load(tmp_path):
    f = tmp_path / "s.yaml"
    disp = tmp_path / "d.yaml"
    disp.write_text((Path(__file__).resolve().parents[1] / "config" / "dispersions.yaml").read_text())
    f.write_text(
        "fault: {t_fail_s: 600, eta: 0.4, profile: progressive, duration_s: 3, stage: 2}\n"
        f"dispersions: {disp}\nseed: 4\n"
    )
    sc = GraphScenario.load(f)
    assert sc.fault_profile() == FaultProfile("progressive", 2, 600.0, 0.4, duration_s=3.0)
    assert sc.dispersions == str(disp) and sc.seed == 4


def test_the_default_scenario_is_case_2_on_a_dispersed_vehicle():
    sc = GraphScenario.load(None)
    assert sc.name == DEFAULT_SCENARIO and sc.dispersions == "default"
    assert sc.fault_profile() == FaultProfile.step(36.78, 0.2412)
    assert all(GraphScenario.load(n).dispersions == "none" for n in ("case1", "case2", "case3", "case4", "nofault"))


def test_injection_and_plan_messages_carry_profiles_phases_and_the_cut_off(cfg, case_plans):
    pytest.importorskip("mav_replan_msgs")
    from mav_replan_ros.ros import conversions as cv

    for p in (
        FaultProfile.step(20.0, 0.3),
        FaultProfile("progressive", 2, 600.0, 0.4, duration_s=3.0),
        FaultProfile("double", 1, 20.0, 0.5, t_second_s=25.0, eta_second=0.3),
    ):
        assert cv.profile_from_injection(cv.injection_msg(p), now_s=0.0) == p
    m = cv.injection_msg(FaultProfile.step(20.0, 0.3))
    m.at_time_s = -1.0  # at once
    assert cv.profile_from_injection(m, now_s=12.5) == FaultProfile.step(12.5, 0.3)
    m.at_time_s = math.nan
    with pytest.raises(InputError, match="at_time_s not finite"):
        cv.profile_from_injection(m, now_s=12.5)
    plan = case_plans[2]
    msg = cv.plan_msg(plan, 3, plan.fault.t, cutoff_energy=-5.8e6)
    assert msg.initial_phase == "ascent" and msg.eta2 == 1.0 and cv.cutoff_from_msg(msg) == -5.8e6
    assert cv.cutoff_from_msg(cv.plan_msg(plan, 3, plan.fault.t)) is None  # NaN: none
