"""simulate(): hooks, recorded trajectories, batches, frozen short scenarios, metrics of a failed run."""

import numpy as np
from numpy.testing import assert_allclose

from sim.names import JOINTS, OBJECT_INDEX, PARTICLES, PHASES
from sim.run import simulate
from sim.scenario import load_scenario
from sim.state import initial_state


def test_on_chunk_gets_every_step_in_order_and_record_stacks_states():
    sc = load_scenario("default", ["duration=0.5"])
    chunks = []
    r = simulate([sc], on_chunk=lambda model, rows: chunks.append(rows.t[:, 0].copy()), chunk=16)
    assert [len(c) for c in chunks] == [16, 16, 16, 2] and sc.steps == 50
    assert_allclose(np.concatenate(chunks), np.arange(1, 51) * 0.01)
    recorded = simulate([sc], record=True, on_chunk=lambda model, rows: None, chunk=7).trajectory
    r = simulate([sc], record=True)
    for a, b in zip(recorded, r.trajectory, strict=True):
        assert np.array_equal(a, b)  # chunked or whole, the same rows
    tr = r.trajectory
    assert tr.t.shape == (51, 1) and tr.phase.shape == (51, 1)
    assert tr.q.shape == (51, 1, len(JOINTS))
    assert tr.pos.shape == (51, 1, len(PARTICLES), 3) and tr.contact.shape == (51, 1, len(PARTICLES))
    assert_allclose(tr.pos[-1], r.final.pos)
    assert_allclose(tr.q[:, 0, :3], tr.pos[:, 0, 0])  # palm_t* is the palm particle's position


def test_state_fields_have_the_documented_shapes():
    r = simulate(
        [load_scenario("default", ["duration=0.1"]), load_scenario("small_object", ["duration=0.1"])]
    )
    s = r.final
    b = 2
    assert s.t.shape == s.phase.shape == s.inst.shape == s.ground_on.shape == s.lift_start.shape == (b,)
    for field in (s.pos, s.vel, s.force, s.stored_force):
        assert field.shape == (b, 16, 3)
    assert s.collided.shape == (b, 16) and s.collided.dtype == bool
    assert s.gap.shape == (b, 15) and s.q.shape == (b, 25) and s.rot.shape == (b, 3, 3)
    assert s.local.shape == (b, 15, 3) and s.arm_target.shape == (b, 3)
    assert_allclose(s.rot @ np.swapaxes(s.rot, 1, 2), np.tile(np.eye(3), (b, 1, 1)), atol=1e-12)
    assert s.held.shape == (b,)
    # the cached chain is the palm-frame view of the world positions
    world = s.pos[:, 0, None, :] + s.local @ np.swapaxes(s.rot, 1, 2)
    assert_allclose(world, s.pos[:, :OBJECT_INDEX], atol=1e-12)


def test_batch_members_do_not_affect_each_other():
    a, b = load_scenario("default"), load_scenario("heavy_object")
    alone = simulate([a]).metrics[0]
    together = simulate([b, a, load_scenario("release")]).metrics[1]
    for key, value in alone.as_dict().items():
        other = together.as_dict()[key]
        if isinstance(value, float):
            assert abs(value - other) < 1e-9, key
        else:
            assert value == other, key


def test_shorter_scenarios_freeze_after_their_duration():
    short = load_scenario("default", ["duration=1.0", "name=short"])
    long = load_scenario("default", ["duration=2.0", "name=long"])
    r = simulate([short, long], record=True)
    assert_allclose(r.final.t, [1.0, 2.0])
    tr = r.trajectory
    assert np.array_equal(tr.pos[100:, 0], np.broadcast_to(tr.pos[100, 0], tr.pos[100:, 0].shape))
    solo = simulate([short]).final
    assert_allclose(r.final.pos[0], solo.pos[0])


def test_metrics_of_a_run_that_never_touches():
    m = simulate([load_scenario("default", ["duration=0.3"])]).metrics[0]
    assert m.aim_error_deg is None and m.palm_speed_after_contact is None and m.drift is None
    assert not m.grasped and not m.passed and m.final_phase == "approach"
    d = m.as_dict()
    assert d["aim_error_deg"] is None and d["passed"] is False
    assert "—" in m.table()


def test_initial_state_is_at_rest_in_the_start_pose():
    from sim.model import build_model

    model = build_model(load_scenario("default", ["hand.start_rotation=[0.1,0.2,0.3]"]))
    s = initial_state(model)
    assert PHASES[s.phase[0]] == "approach" and s.t[0] == 0.0
    assert_allclose(s.q[0, 3:6], [0.1, 0.2, 0.3])
    assert_allclose(s.vel, 0.0) and s.inst[0] and s.ground_on[0]
    assert np.isnan(s.lift_start[0]) and np.isnan(s.arm_target).all()


def test_a_diverging_run_stops_and_names_the_step_and_the_cause():
    # a 10 g ball on the paper's ground spring at 1e9 N/m, dt = 0.01 s: explicit Euler blows up
    sc = load_scenario("default", ["ground=paper", "ground_spring.k=1000000000.0", "object.mass=0.01"])
    m = simulate([sc]).metrics[0]
    assert m.diverged is not None and "diverged at step" in m.diverged and "ground spring" in m.diverged
    assert not m.passed and not m.checks["not_diverged"]
    fine = simulate([load_scenario("default")]).metrics[0]
    assert fine.diverged is None and fine.passed


def test_an_object_thrown_out_of_the_workspace_never_passes():
    m = simulate([load_scenario("default", ["hand.lift_force=100000.0"])]).metrics[0]
    assert m.left_workspace or m.diverged
    assert not m.passed
