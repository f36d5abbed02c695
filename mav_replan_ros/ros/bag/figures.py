"""Flight figure from a recording: altitude, speed, mass, thrust direction; fault and replans marked."""

from __future__ import annotations

import numpy as np
from rclpy.serialization import deserialize_message

from .. import topics as T
from .bagio import iter_raw


def flight_figure(mcap_path, png_path, t_fail=None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t, alt, spd, mass, u = [], [], [], [], []
    fault_t, plan_t = None, []
    state_cls, fault_cls, plan_cls = T.TOPICS[T.STATE][1], T.TOPICS[T.FAULT][1], T.TOPICS[T.PLAN][1]
    for k, (recorded, _, _, data) in enumerate(iter_raw(mcap_path)):
        topic = T.key(recorded)  # in whatever namespace it was recorded
        if topic == T.STATE:
            if k % 5:  # every 5th sample is plenty for a figure
                continue
            m = deserialize_message(data, state_cls)
            t.append(m.t_s)
            alt.append(m.altitude_m / 1e3)
            spd.append(np.linalg.norm(m.velocity_mps))
            mass.append(m.mass_kg)
            u.append(m.thrust_direction)
        elif topic == T.FAULT:
            fault_t = deserialize_message(data, fault_cls).detection_time_s
        elif topic == T.PLAN:
            p = deserialize_message(data, plan_cls)
            if p.plan_id > 0:
                plan_t.append(p.initial_time_s)
    ua = np.array(u) if u else np.zeros((0, 3))
    fig, ax = plt.subplots(4, 1, figsize=(8, 9), sharex=True, constrained_layout=True)
    ax[0].plot(t, alt)
    ax[0].set_ylabel("altitude [km]")
    ax[1].plot(t, spd)
    ax[1].set_ylabel("speed [m/s]")
    ax[2].plot(t, mass)
    ax[2].set_ylabel("mass [kg]")
    for k, lab in enumerate("xyz"):
        ax[3].plot(t, ua[:, k] if len(ua) else [], label=f"u_{lab}")
    ax[3].set_ylabel("thrust direction (MCI)")
    ax[3].set_xlabel("time since launch [s]")
    ax[3].legend(loc="lower right", fontsize=8)
    for a in ax:
        if t_fail is not None:
            a.axvline(t_fail, color="tab:red", lw=1, ls="--", label="fault")
        if fault_t is not None:
            a.axvline(fault_t, color="tab:red", lw=1, label="detected")
        for pt in plan_t:
            a.axvline(pt, color="tab:green", lw=1, ls=":")
    ax[0].set_title("MAV flight (red dashed: fault injected, red: detected, green dotted: replans take over)")
    fig.savefig(png_path, dpi=110)
    plt.close(fig)
