"""Synthetic sit-to-stand requirements (format humoc-sts-requirements v1) for device tests:
smooth support paths like those of the severely impaired rising (Fig. 6.8), starting and
ending at rest, scaled by body size; the knee turns about the ankle on a circle."""

from __future__ import annotations

import numpy as np


def synthetic_requirements(
    scale: float = 1.0, nodes=(11, 16), durations=(0.25, 0.65), handle: bool = False
) -> dict:
    times = [np.linspace(0.0, d, n) for d, n in zip(durations, nodes, strict=True)]
    total = sum(durations)
    t = np.r_[times[0], times[1] + durations[0]]
    s = t / total
    progress = 3 * s**2 - 2 * s**3  # at rest at both ends
    bump = np.sin(np.pi * s) ** 2
    shank = 0.48 * scale
    tilt = 0.55 * (1 - progress)
    knee = np.vstack([shank * np.sin(tilt), shank * np.cos(tilt) - 0.01])
    trunk = np.vstack(
        [
            scale * (-0.13 + 0.13 * progress + 0.06 * bump),
            scale * (0.55 + 0.40 * progress),
        ]
    )
    forearm = np.vstack(
        [scale * (0.08 + 0.35 * progress), scale * (0.69 + 0.53 * progress - 0.03 * bump)]
    )
    weight = 650.0 * scale**2
    forces = {
        "support_mid_trunk": np.vstack([60 * bump, 0.4 * weight * bump]),
        "support_knee": np.vstack([-50 * (1 - progress), 2.0 * bump]),
        "support_forearm": np.vstack([20 * bump - 5, 40 + 40 * bump]),
    }
    points = {"support_mid_trunk": trunk, "support_knee": knee, "support_forearm": forearm}
    level = "severely-impaired"
    if handle:
        level = "moderately-impaired"
        points = {
            "wrist": np.vstack([scale * (0.35 + 0.12 * progress), scale * (0.62 + 0.30 * progress)])
        }
        forces = {"wrist": np.vstack([-30 * bump, 0.25 * weight * bump + 20])}
    return {
        "format": "humoc-sts-requirements",
        "version": 1,
        "subject": {"scale": scale},
        "level": level,
        "converged": True,
        "phases": [
            {"name": name, "duration_s": d, "time_s": list(tt)}
            for name, d, tt in zip(("preparation", "transfer"), durations, times, strict=True)
        ],
        "support_points": {
            k: {"position_m": points[k].T.tolist(), "force_n": forces[k].T.tolist()} for k in points
        },
    }
