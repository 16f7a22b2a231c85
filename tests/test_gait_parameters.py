"""Gait parameters (§1.2.1, Table 5.5) and heel-strike orbital energies (Table 5.6) on a
synthetic walk whose every parameter is known."""

from __future__ import annotations

import numpy as np
import pytest

from humoc.mocap import EventKind, GaitEvent, Side
from humoc.stability import (
    PostImpact,
    gait_parameters,
    heel_strike_energies,
    steps_from_events,
    support_phase_energy,
)
from humoc.stability.contact import estimated_centre_of_pressure, stance_intervals
from humoc.stability.gait import heel_strike_base

SPEED, STEP, WIDTH, STEP_TIME, DOUBLE = 1.2, 0.6, 0.2, 0.5, 0.1
RATE = 200.0


def synthetic_walk():
    """Heel strikes every 0.5 s alternating right/left, toe offs 0.1 s after the other's strike.

    The COM moves at constant speed with heel strikes when it is 0.25 m behind the front heel;
    a stance heel stays where it struck, a swinging heel moves linearly to its next place.
    """
    time = np.arange(0.0, 3.0 + 1e-9, 1 / RATE)
    com = np.stack([SPEED * time, np.zeros_like(time), np.full_like(time, 0.9)], axis=1)
    velocity = np.tile([SPEED, 0.0, 0.0], (time.size, 1))
    events, strikes = [], {Side.RIGHT: [], Side.LEFT: []}
    for k in range(6):
        side = Side.RIGHT if k % 2 == 0 else Side.LEFT
        t = 0.25 + k * STEP_TIME
        events.append(GaitEvent(EventKind.HEEL_STRIKE, side, t, "synthetic"))
        events.append(GaitEvent(EventKind.TOE_OFF, side, t - STEP_TIME + DOUBLE, "synthetic"))
        strikes[side].append((t, SPEED * t + 0.25))
    heels = {}
    for side, places in strikes.items():
        y = WIDTH / 2 if side is Side.LEFT else -WIDTH / 2
        x = np.interp(time, [t for t, _ in places], [p for _, p in places])
        heels[side] = np.stack([x, np.full_like(time, y), np.full_like(time, 0.05)], axis=1)
    return time, com, velocity, events, heels


def test_gait_parameters_of_a_synthetic_walk():
    time, com, velocity, events, heels = synthetic_walk()
    steps = steps_from_events(events)
    assert len(steps) == 5 and [s.side for s in steps[:2]] == [Side.LEFT, Side.RIGHT]
    params = gait_parameters(events, time, com, velocity, heels)
    assert params.gait_velocity_m_s == pytest.approx(SPEED, rel=1e-12)
    for side in (Side.LEFT, Side.RIGHT):
        p = params.per_side[side]
        assert p["step_length_m"] == pytest.approx(SPEED * STEP_TIME, rel=1e-9)
        assert p["step_width_m"] == pytest.approx(WIDTH, rel=1e-12)
        assert p["step_duration_s"] == pytest.approx(STEP_TIME)
        assert p["double_support_s"] == pytest.approx(DOUBLE)
        assert p["single_support_s"] == pytest.approx(STEP_TIME - DOUBLE)
        assert p["stance_fraction"] == pytest.approx((STEP_TIME + DOUBLE) / (2 * STEP_TIME))
        assert p["front_foot_outreach_m"] == pytest.approx(0.25, abs=1e-9)
        assert p["rear_foot_outreach_m"] == pytest.approx(SPEED * STEP_TIME - 0.25, abs=1e-9)
    for record in params.steps:  # FFO + RFO = step length (Table 5.5's columns add up)
        assert record.front_foot_outreach_m + record.rear_foot_outreach_m == pytest.approx(
            record.length_m, abs=1e-12
        )


def test_residual_orbital_energy_switches_the_pendulum_base_at_heel_strike():
    time, com, velocity, events, heels = synthetic_walk()
    toes = {s: h + [0.2, 0.0, 0.0] for s, h in heels.items()}

    def base(side, at):
        intervals = stance_intervals(events, side, time[0], time[-1])
        cop = estimated_centre_of_pressure(heels[side], toes[side], intervals, time)
        points = np.stack([np.interp(at, time, cop[:, i]) for i in range(3)], axis=1)
        return points, ["markers"] * len(at)

    energies = heel_strike_energies(events, time, com, velocity, base, PostImpact.HEEL_STRIKE)
    assert len(energies) == 5
    omega2 = 9.81 / 0.9
    for e in energies:
        # eq. (4.26) with the rear foot's CoP before and the front heel after the strike
        t = e.heel_strike_s
        com_x = SPEED * t
        rear_x = e.base_before_m[0]
        assert e.energy_before[0] == pytest.approx(
            0.5 * SPEED**2 - 0.5 * omega2 * (com_x - rear_x) ** 2, rel=1e-9
        )
        assert e.base_after_m[0] == pytest.approx(com_x + 0.25, abs=1e-9)  # front heel
        assert e.energy_after[0] == pytest.approx(0.5 * SPEED**2 - 0.5 * omega2 * 0.25**2)
        # eq. (5.3): with no velocity change the jump is the outreach difference alone
        assert e.velocity_loss_m_s == pytest.approx(0.0, abs=1e-12) or e is energies[-1]
        assert e.loss[0] == pytest.approx(
            -0.5 * omega2 * (0.25**2 - (com_x - rear_x) ** 2), rel=1e-9
        )
    delayed = heel_strike_energies(
        events, time, com, velocity, base, PostImpact.END_OF_DOUBLE_SUPPORT
    )
    assert [d.post_impact_s - d.heel_strike_s for d in delayed[:-1]] == pytest.approx([DOUBLE] * 4)
    assert np.isnan(delayed[-1].energy_after).all()  # no toe off after the last strike
    energy, support, _ = support_phase_energy(events, time, com, velocity, base)
    k = np.searchsorted(time, energies[1].heel_strike_s)
    assert support[k - 1] == str(energies[0].side) and support[k] == str(energies[1].side)
    assert energy[k, 0] == pytest.approx(energies[1].energy_after[0], rel=1e-6)


def test_heel_strike_bases_give_the_outreach_form_of_eq_5_3():
    time, com, velocity, events, heels = synthetic_walk()
    base = heel_strike_base(events, time, heels)
    params = gait_parameters(events, time, com, velocity, heels)
    energies = heel_strike_energies(events, time, com, velocity, base)
    omega2 = 9.81 / 0.9
    for e, step in zip(energies, params.steps, strict=True):
        rfo, ffo = step.rear_foot_outreach_m, step.front_foot_outreach_m
        assert e.energy_before[0] == pytest.approx(0.5 * SPEED**2 - 0.5 * omega2 * rfo**2)
        assert e.energy_after[0] == pytest.approx(0.5 * SPEED**2 - 0.5 * omega2 * ffo**2)
        # (5.3) with no velocity loss: dE = -(FFO^2 - RFO^2) omega0^2 / 2
        assert e.loss[0] == pytest.approx(-0.5 * omega2 * (ffo**2 - rfo**2), rel=1e-9)
        # lateral: the base is the heel strike location of the supporting foot
        assert abs(e.base_after_m[1]) == pytest.approx(WIDTH / 2)
        assert e.base_after_m[1] * e.base_before_m[1] < 0
