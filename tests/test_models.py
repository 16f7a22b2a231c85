"""The thesis's human models: structure, bounds, inertial consistency and kinematics."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from humoc.anthropometry import PROSTHETIC_SHANKS, preset, segment_table
from humoc.dynamics import load_biorbd_model
from humoc.errors import InputError
from humoc.model import (
    PLUG_IN_GAIT_FULL_BODY,
    TABLE_B1,
    DofKind,
    Side,
    biomod_text,
    build_gait_model,
    build_prosthetic_model,
    prosthetic_variant,
)

RNG = np.random.default_rng(20261213)


def random_pose(model, rng=RNG):
    low = np.array([d.position_bounds[0] for d in model.tree.dofs])
    high = np.array([d.position_bounds[1] for d in model.tree.dofs])
    return low + (high - low) * rng.random(model.nq)


def standing_pose(model):
    """Upright: every DoF at the value inside its bounds closest to 0, pelvis at hip height."""
    q = np.array([np.clip(0.0, *d.position_bounds) for d in model.tree.dofs])
    if "pelvis_transZ" in model.dof_names:
        t = model.segment_table
        q[model.dof_names.index("pelvis_transZ")] = (
            t["thigh"].length_m + t["shank"].length_m + t.foot_height_m
        )
    return q


# --- structure -------------------------------------------------------------------------------


def test_gait_model_has_the_34_dofs_of_appendix_b_in_order(gait_model):
    assert gait_model.nq == 34
    assert gait_model.dof_names == tuple(f"{joint}_{dof}" for joint, dof, *_ in TABLE_B1)
    for dof, (_, _, low, high, description) in zip(gait_model.tree.dofs, TABLE_B1, strict=True):
        assert dof.position_bounds == (low, high)
        assert dof.velocity_bounds == (-10.0, 10.0)  # Table B.2
        assert dof.description == description
    actuated = [d for d in gait_model.tree.dofs if d.actuated]
    assert len(actuated) == 28  # Table B.3: every rotational DoF but the pelvis's
    assert all(d.torque_bounds == (-50.0, 50.0) for d in actuated)
    assert not any(d.actuated for d in gait_model.tree.dofs if d.name.startswith("pelvis"))


def test_cardan_sequence_is_y_x_z_for_every_3dof_joint(gait_model):
    for segment in gait_model.tree.segments:
        rotations = "".join(str(a) for a in segment.rotations)
        assert rotations in ("", "y", "yxz")
    assert "".join(str(a) for a in gait_model.tree.segment("pelvis").translations) == "xyz"


def test_torque_limit_is_configurable():
    model = build_gait_model(preset("adult-male-unimpaired"), torque_limit_nm=150.0)
    assert {d.torque_bounds for d in model.tree.dofs if d.actuated} == {(-150.0, 150.0)}
    with pytest.raises(InputError, match="torque_limit_nm"):
        build_gait_model(preset("adult-male-unimpaired"), torque_limit_nm=0.0)


def test_each_foot_is_a_contact_triangle(gait_model):
    names = {c.name for c in gait_model.tree.contact_points}
    assert names == {f"{p}_{s}" for p in ("heel", "hallux", "meta5") for s in ("left", "right")}
    table = gait_model.segment_table
    for side, lateral in (("left", 1.0), ("right", -1.0)):
        heel, hallux, meta5 = (
            np.array(gait_model.tree.contact_point(f"{p}_{side}").position)
            for p in ("heel", "hallux", "meta5")
        )
        assert heel[2] == hallux[2] == meta5[2] == pytest.approx(-table.foot_height_m)
        assert hallux[0] - heel[0] == pytest.approx(table["foot"].length_m)
        assert np.sign(meta5[1]) == lateral  # Meta5 on the outside of the foot
        assert np.linalg.norm(np.cross(hallux - heel, meta5 - heel)) > 1e-3  # a real triangle


def test_plug_in_gait_markers_are_all_present_and_sided(gait_model):
    pig = {m.name: m for m in gait_model.tree.markers if m.group == "plug-in-gait"}
    assert set(pig) == set(PLUG_IN_GAIT_FULL_BODY)
    for name, marker in pig.items():
        if name[0] in "LR" and name not in ("RBAK",):
            side = "left" if name[0] == "L" else "right"
            if marker.segment.endswith(("_left", "_right")):
                assert marker.segment.endswith(side)
            else:
                assert np.sign(marker.position[1]) == (1 if side == "left" else -1)


def test_prosthetic_variant(prosthetic_model):
    model = prosthetic_model
    assert model.nq == 23  # 34 minus neck (3), shoulders (6), elbows (2)
    assert not any(n.startswith(("head_", "shoulder_", "elbow_")) for n in model.dof_names)
    shank = model.tree.segment("shank_left")
    assert shank.mass_kg == PROSTHETIC_SHANKS["transfem-gen1"].mass_kg
    assert model.tree.segment("shank_right").mass_kg == pytest.approx(
        model.segment_table["shank"].mass_kg
    )
    ankle = model.tree.segment("foot_left").joint_position
    assert ankle == (0.0, 0.0, -0.41)
    thesis_count = build_prosthetic_model(
        preset("adult-female-prosthetic"),
        PROSTHETIC_SHANKS["transfem-gen2"],
        rigid_joints=("head", "shoulder"),
    )
    assert thesis_count.nq == 25
    with pytest.raises(InputError, match="rigid_joints"):
        build_prosthetic_model(
            preset("adult-female-prosthetic"),
            PROSTHETIC_SHANKS["transfem-gen1"],
            rigid_joints=("spine",),
        )
    with pytest.raises(InputError, match="com_m"):
        build_prosthetic_model(preset("adult-female-prosthetic"), {"length_m": 0.4})


def test_prosthetic_variant_of_a_built_model_is_the_builders_tree():
    """With the table's shank geometry on that side, the variant of the 34-DoF model is the
    tree :func:`build_prosthetic_model` builds; otherwise the built model's geometry stays."""
    subject = preset("adult-female-prosthetic")
    shank = PROSTHETIC_SHANKS["transfem-gen2"]
    for side, rigid in (("left", ("head", "shoulder", "elbow")), ("right", ("head", "shoulder"))):
        built = build_prosthetic_model(subject, shank, side=side, rigid_joints=rigid)
        intact = build_gait_model(subject, side_segments={(side, "shank"): shank})
        variant = prosthetic_variant(intact, shank, side=side, rigid_joints=rigid)
        assert variant.tree == built.tree
        assert variant.nq == (23 if "elbow" in rigid else 25)
    plain = build_gait_model(subject)
    variant = prosthetic_variant(plain, shank)
    assert variant.tree.segment("foot_left").joint_position == (
        plain.tree.segment("foot_left").joint_position
    )
    removed = plain.tree.segment("shank_left").mass_kg - shank.mass_kg
    assert variant.tree.total_mass_kg == pytest.approx(plain.tree.total_mass_kg - removed)
    with pytest.raises(InputError, match="rigid_joints"):
        prosthetic_variant(plain, shank, rigid_joints=("pelvis",))
    with pytest.raises(InputError, match="side"):
        prosthetic_variant(plain, shank, side="middle")


def test_the_prosthetic_side_is_a_side_or_its_string():
    """``side="right"`` builds the tree of ``Side.RIGHT``, with the right shank replaced; any
    other word is refused naming the option and both sides."""
    subject = preset("adult-female-prosthetic")
    shank = PROSTHETIC_SHANKS["transfem-gen1"]
    by_word = build_prosthetic_model(subject, shank, side="right")
    by_member = build_prosthetic_model(subject, shank, side=Side.RIGHT)
    assert by_word.tree == by_member.tree
    assert by_word.tree.segment("shank_right").mass_kg == pytest.approx(shank.mass_kg)
    assert by_word.tree.segment("shank_left").mass_kg != pytest.approx(shank.mass_kg)
    with pytest.raises(InputError) as error:
        build_prosthetic_model(subject, shank, side="Left ")
    assert error.value.field == "side"
    assert "'left'" in error.value.fix and "'right'" in error.value.fix


def test_sts_model_structure(sts_model):
    assert sts_model.dof_names == (
        "ankle_rotY",
        "knee_rotY",
        "hip_rotY",
        "lumbo_sacral_rotY",
        "xiphoid_rotY",
        "cervicale_rotY",
        "shoulder_rotY",
        "elbow_rotY",
    )
    assert all(d.kind is DofKind.ROTATION and d.actuated for d in sts_model.tree.dofs)
    assert sts_model.tree.segments[0].name == "feet" and sts_model.tree.segments[0].dofs == ()
    # merged limbs: twice the one-sided segment mass
    table = sts_model.segment_table
    assert sts_model.tree.segment("thigh").mass_kg == pytest.approx(2 * table["thigh"].mass_kg)
    assert sts_model.tree.segment("forearm").mass_kg == pytest.approx(2 * table["forearm"].mass_kg)
    support = {m.name for m in sts_model.tree.markers if m.group == "support"}
    assert support == {"support_mid_trunk", "support_knee", "support_forearm"}
    assert sts_model.tree.contact_point("chair_contact").segment == "pelvis"


# --- inertial consistency --------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["gait3d", "sts2d"])
def test_segment_masses_sum_to_subject_mass(all_models, functions, kind):
    model = all_models[kind]
    assert model.tree.total_mass_kg == pytest.approx(model.subject.mass_kg, rel=1e-12)
    biorbd_mass = float(ca.evalf(functions[kind].biorbd_model.mass().to_mx()))
    assert biorbd_mass == pytest.approx(model.subject.mass_kg, rel=1e-9)


def test_prosthetic_model_mass_replaces_the_biological_shank(prosthetic_model):
    model = prosthetic_model
    expected = (
        model.subject.mass_kg
        - model.segment_table["shank"].mass_kg
        + PROSTHETIC_SHANKS["transfem-gen1"].mass_kg
    )
    assert model.tree.total_mass_kg == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("kind", ["gait3d", "prosthetic3d", "sts2d"])
def test_standing_com_height_is_plausible(all_models, functions, kind):
    model = all_models[kind]
    com = np.asarray(functions[kind].centre_of_mass(standing_pose(model))).ravel()
    assert 0.55 <= com[2] / model.subject.height_m <= 0.58
    assert abs(com[1]) < 0.01 * model.subject.height_m


@pytest.mark.parametrize("kind", ["gait3d", "prosthetic3d", "sts2d"])
def test_mass_matrix_is_symmetric_positive_definite(all_models, functions, kind):
    model = all_models[kind]
    for _ in range(5):
        matrix = np.asarray(functions[kind].mass_matrix(random_pose(model)))
        assert np.allclose(matrix, matrix.T, atol=1e-12)
        assert np.linalg.eigvalsh(matrix).min() > 1e-6


def test_biorbd_reads_the_bounds_and_names_written(gait_model, functions):
    biorbd_model = functions["gait3d"].biorbd_model
    names = [n.to_string() for n in biorbd_model.nameDof()]
    assert len(names) == gait_model.nq
    ranges = [r for s in range(biorbd_model.nbSegment()) for r in biorbd_model.segment(s).QRanges()]
    assert [(r.min(), r.max()) for r in ranges] == [d.position_bounds for d in gait_model.tree.dofs]


def test_biomod_text_is_loadable_from_a_file(tmp_path, sts_model):
    path = tmp_path / "sts.bioMod"
    path.write_text(biomod_text(sts_model.tree, "test"))
    assert load_biorbd_model(path).nbQ() == 8


# --- kinematics ------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["gait3d", "prosthetic3d", "sts2d"])
def test_each_dof_moves_exactly_the_points_downstream_of_it(all_models, functions, kind):
    model, f = all_models[kind], functions[kind]
    tree = model.tree
    segment_of = {m.name: m.segment for m in (*tree.markers, *tree.contact_points)}
    q0 = random_pose(model)
    base = np.asarray(f.marker_positions(q0))
    dof_segment = [s.name for s in tree.segments for _ in s.dofs]
    step = 1e-6
    for k in range(model.nq):
        q = q0.copy()
        q[k] += step
        moved = np.linalg.norm(np.asarray(f.marker_positions(q)) - base, axis=0) > 1e-12
        for j, name in enumerate(f.point_names):
            downstream = dof_segment[k] in tree.chain(segment_of[name])
            if not downstream:
                assert not moved[j], f"{model.dof_names[k]} moved {name}"
        assert any(
            moved[j]
            for j, name in enumerate(f.point_names)
            if dof_segment[k] in tree.chain(segment_of[name])
        ), f"{model.dof_names[k]} moves nothing"


@pytest.mark.parametrize("kind", ["gait3d", "sts2d"])
def test_marker_jacobian_matches_finite_differences(all_models, functions, kind):
    model, f = all_models[kind], functions[kind]
    q_sym = ca.MX.sym("q", model.nq)
    jacobian = ca.Function("J", [q_sym], [ca.jacobian(ca.vec(f.marker_positions(q_sym)), q_sym)])
    q0 = random_pose(model)
    analytic = np.asarray(jacobian(q0))
    step = 1e-6
    numeric = np.zeros_like(analytic)
    for k in range(model.nq):
        dq = np.zeros(model.nq)
        dq[k] = step
        plus = np.asarray(f.marker_positions(q0 + dq)).ravel(order="F")
        minus = np.asarray(f.marker_positions(q0 - dq)).ravel(order="F")
        numeric[:, k] = (plus - minus) / (2 * step)
    # central differences: error O(step^2 * |d3x/dq3|) ~ 1e-12 m, plus rounding ~ 1e-10
    assert np.max(np.abs(analytic - numeric)) < 1e-7


def _rot(axis, angle):
    c, s = np.cos(angle), np.sin(angle)
    return {
        "x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
        "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
        "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]),
    }[axis]


def test_hip_rotation_follows_the_cardan_sequence_of_eq_2_32(gait_model, functions):
    f = functions["gait3d"]
    names = gait_model.dof_names
    q = np.zeros(gait_model.nq)
    q[names.index("pelvis_transZ")] = 0.9
    q[names.index("knee_right_rotY")] = 0.03
    angles = {"y": 0.4, "x": -0.3, "z": 0.2}
    for axis, angle in angles.items():
        q[names.index(f"hip_right_rot{axis.upper()}")] = angle
    rotation = _rot("y", angles["y"]) @ _rot("x", angles["x"]) @ _rot("z", angles["z"])
    hip = f.point_position(q, "hip_joint_centre_right")
    marker = gait_model.tree.marker("RTHI")
    expected = hip + rotation @ np.array(marker.position)
    assert np.allclose(f.point_position(q, "RTHI"), expected, atol=1e-12)


def test_sign_conventions_of_table_b1(gait_model, functions):
    f = functions["gait3d"]
    names = gait_model.dof_names
    q = standing_pose(gait_model)

    def moved(dof, point, delta=0.1):
        q1 = q.copy()
        q1[names.index(dof)] += delta
        return f.point_position(q1, point) - f.point_position(q, point)

    assert moved("knee_right_rotY", "heel_right")[0] < 0  # knee flexion: the foot goes back
    assert moved("hip_right_rotY", "heel_right")[0] < 0  # positive rotY = hip extension
    assert moved("hip_right_rotX", "heel_right")[1] > 0  # right-hip adduction: toward +y
    assert moved("hip_left_rotX", "heel_left")[1] > 0  # left-hip abduction: toward +y
    assert moved("elbow_right_rotY", "RFIN", -0.1)[0] > 0  # elbow flexion is negative
    assert moved("shoulder_right_rotX", "RELB", -0.1)[1] < 0  # right-shoulder abduction < 0


def test_forearm_support_point_is_0_2_m_from_the_elbow(sts_model, functions):
    f = functions["sts2d"]
    for _ in range(3):
        q = random_pose(sts_model)
        distance = np.linalg.norm(
            f.point_position(q, "support_forearm") - f.point_position(q, "elbow")
        )
        assert distance == pytest.approx(0.2, abs=1e-12)


# --- dynamics --------------------------------------------------------------------------------


def test_static_ankle_torque_balances_gravity(sts_model, functions):
    """At rest, the ankle torque is minus g times the moment about the ankle of all mass above
    the fixed feet (tau = dV/dq, with V the potential energy)."""
    f = functions["sts2d"]
    feet = sts_model.tree.segment("feet")
    mass_above = sts_model.tree.total_mass_kg - feet.mass_kg
    for lean in (-0.2, 0.0, 0.15):
        q = np.zeros(8)
        q[0] = lean
        q[2] = 0.3  # some hip flexion so the trunk moves the COM forward
        tau = np.asarray(f.inverse_dynamics(q, np.zeros(8), np.zeros(8))).ravel()
        com_x = float(np.asarray(f.centre_of_mass(q)).ravel()[0])
        feet_com_x = feet.joint_position[0] + feet.com[0]
        ankle_x = f.point_position(q, "ankle")[0]
        moment = sts_model.tree.total_mass_kg * com_x - feet.mass_kg * feet_com_x
        moment -= mass_above * ankle_x
        # the bioMod stores 9 significant digits, hence rel=1e-7
        assert tau[0] == pytest.approx(-9.81 * moment, rel=1e-7)


@pytest.mark.parametrize("kind", ["gait3d", "sts2d"])
def test_forward_dynamics_inverts_inverse_dynamics(all_models, functions, kind):
    model, f = all_models[kind], functions[kind]
    q = random_pose(model)
    qdot = RNG.normal(size=model.nq)
    qddot = RNG.normal(size=model.nq)
    tau = f.inverse_dynamics(q, qdot, qddot)
    assert np.allclose(np.asarray(f.forward_dynamics(q, qdot, tau)).ravel(), qddot, atol=1e-8)


def test_segment_table_is_used_unchanged(gait_model):
    table = segment_table(gait_model.subject)
    assert gait_model.tree.segment("thigh_left").mass_kg == table["thigh"].mass_kg
    assert gait_model.tree.segment("head").com == (0.0, 0.0, table["head"].com_m)
