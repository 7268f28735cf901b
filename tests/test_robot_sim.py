"""The simulated robot end to end: a parked gripper changes no scene, the angle sign holds in physics,
Perc reads the part segmentation, and the oracle succeeds on >= 95 % of single-object trials."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("mujoco")

from graspclip.grasp import Grasp, angle_difference  # noqa: E402
from graspclip.ontology import load_ontology  # noqa: E402
from graspclip.robot.approach import DepthScene  # noqa: E402
from graspclip.robot.calibration import calibration_from_scene  # noqa: E402
from graspclip.robot import trial as trial_module  # noqa: E402
from graspclip.robot.controller import Execution, SimRobot  # noqa: E402
from graspclip.robot.gripper import LEFT_JOINT, PREFIX, gripper_attachment  # noqa: E402
from graspclip.robot.label_checks import GraspLabelChecker  # noqa: E402
from graspclip.robot.outcomes import NOT_HELD  # noqa: E402
from graspclip.robot.perception import perceive  # noqa: E402
from graspclip.robot.planner import plan_grasp  # noqa: E402
from graspclip.robot.predictors import OraclePredictor  # noqa: E402
from graspclip.robot.transforms import project_to_image  # noqa: E402
from graspclip.robot.trial import TrialRunner  # noqa: E402
from graspclip.scenes import SceneConfig, SceneGenerator, SpawnPose  # noqa: E402

IMAGE = 160
KNIFE_YAW = math.radians(35.0)  # not axis-aligned, so a sign error would show as a wrong angle
# Single-object oracle trials draw from a pool of ten instances of ten categories (flat tools,
# a hammer, a container, a heavy pan, a bottle), like the paper's held-out test objects.
POOL = ("knife_01", "spoon_02", "hammer_00", "mug_00", "pan_00", "bottle_00", "scissors_01", "screwdriver_00",
        "ladle_00", "tongs_00")
ORACLE_TRIALS = 40
MIN_ORACLE_SUCCESS = 0.95


@pytest.fixture(scope="module")
def gen():
    g = SceneGenerator(SceneConfig(image_size=IMAGE))
    yield g
    g.close()


def _knife_world(gen):
    yaw = np.array([math.cos(KNIFE_YAW / 2), 0.0, 0.0, math.sin(KNIFE_YAW / 2)])
    return gen.generate_world(5, ["knife_00"], spawn_poses=[SpawnPose(np.array([0.05, -0.03, 0.003]), yaw)],
                              attachments=[gripper_attachment()])


@pytest.fixture(scope="module")
def knife(gen):
    return _knife_world(gen)


def test_the_parked_gripper_changes_nothing_in_the_scene(gen, knife):
    yaw = np.array([math.cos(KNIFE_YAW / 2), 0.0, 0.0, math.sin(KNIFE_YAW / 2)])
    plain = gen.generate(5, ["knife_00"], spawn_poses=[SpawnPose(np.array([0.05, -0.03, 0.003]), yaw)])
    assert np.array_equal(plain.rgb, knife.scene.rgb) and np.array_equal(plain.depth, knife.scene.depth)
    assert knife.model.body(f"{PREFIX}/base").id > 0 and plain.objects[0].position == pytest.approx(
        knife.scene.objects[0].position)


def _drawn_across_handle(scene, part_names) -> Grasp:
    """A grasp drawn on the image: across the handle's pixels, at their centre, 1.6x their width."""
    handle = scene.part_seg == part_names.index("handle")
    rows, cols = np.nonzero(handle)
    pts = np.stack([cols + 0.5, rows + 0.5], axis=1)
    centre = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - centre, full_matrices=False)
    along = vt[0]  # the handle's long axis in pixels
    across = np.array([-along[1], along[0]])
    width_px = np.ptp((pts - centre) @ across)
    # the closing axis as a pixel vector is (cos t, -sin t): image y points down
    theta = math.atan2(-across[1], across[0])
    return Grasp(float(centre[0]), float(centre[1]), theta, 1.6 * float(width_px), 6.0)


def _finger_angle_in_image(robot: SimRobot, calib) -> float:
    m, d = robot.model, robot.data
    left, right = (d.geom_xpos[m.geom(f"{PREFIX}/{side}/pad").id] for side in ("left", "right"))
    uv, _ = project_to_image(np.stack([left, right]), calib)
    v = uv[1] - uv[0]
    return math.atan2(-v[1], v[0])


def test_a_grasp_drawn_across_the_handle_closes_the_fingers_across_it(knife):
    scene = knife.scene
    calib = calibration_from_scene(scene)
    depth = DepthScene(calib.depth_to_metres(scene.depth), calib)
    grasp = _drawn_across_handle(scene, list(scene.part_names))
    # Across the handle is ~35 + 90 degrees on screen (counter-clockwise, image y down).
    assert angle_difference(grasp.theta, KNIFE_YAW + math.pi / 2) < math.radians(8)
    robot = SimRobot(knife, 1)
    plan = plan_grasp(grasp, depth)
    assert plan.ok, plan.reason
    done = robot.execute(plan.plan)
    assert done.held == (0,) and "handle" in done.touched_parts[0]
    assert angle_difference(_finger_angle_in_image(robot, calib), grasp.theta) < math.radians(3)
    opening = 2 * robot.data.qpos[robot.model.joint(LEFT_JOINT).qposadr[0]]
    assert 0.005 < opening < grasp.width * calib.fx and opening < 0.03  # closed onto the handle, not empty
    # Turned a quarter turn, the same grasp runs along the handle: it cannot hold it.
    along = Grasp(grasp.x, grasp.y, grasp.theta + math.pi / 2, grasp.width, grasp.height)
    plan = plan_grasp(along, depth)
    assert not plan.ok or robot.execute(plan.plan).held == ()


def test_perception_reads_part_and_affordance(knife):
    scene, ont = knife.scene, load_ontology()
    on_handle = _drawn_across_handle(scene, list(scene.part_names))
    assert perceive(scene, on_handle, "cut", "knife", ont).ok
    assert perceive(scene, on_handle, "cut", None, ont).ok  # task-only: any object affording it
    blade = next(g.grasp for g in scene.objects[0].grasps if g.part == "blade")
    check = perceive(scene, blade, "cut", "knife", ont)
    assert not check.ok and check.part == "blade" and "needs the handle" in check.reason
    assert not perceive(scene, on_handle, "cut", "fork", ont).ok  # the wrong object
    assert not perceive(scene, Grasp(3, 3, 0, 5, 3), "cut", "knife", ont).ok  # the table


def test_after_a_missed_lift_the_robot_looks_again_at_the_scene_as_it_is(gen):
    """release_and_settle parks the hand out of view; the new image's segmentation follows the
    scene generator's conventions (a miss leaves the knife where it was)."""
    knife = _knife_world(gen)  # its own world: a SimRobot takes the world's state now as the settled one
    scene = knife.scene
    calib = calibration_from_scene(scene)
    robot = SimRobot(knife, 1)
    miss = plan_grasp(Grasp(12.0, 12.0, 0.0, 10.0, 6.0), DepthScene(calib.depth_to_metres(scene.depth), calib))
    assert miss.ok, miss.reason  # a corner of the bare table: plannable, nothing to hold
    assert robot.execute(miss.plan).held == ()
    assert robot.release_and_settle(scene.config.settle_speed)
    rgb, depth, geoms = gen.render(knife)
    instance_seg, part_seg = robot.segmentation(geoms, scene.part_names)
    assert np.array_equal(instance_seg, scene.instance_seg) and np.array_equal(part_seg, scene.part_seg)
    assert np.nanmax(np.abs(depth - scene.depth)) < 1e-3  # the hand is out of view, the knife unmoved


def test_an_empty_lift_gets_one_second_try_counted_apart(gen, monkeypatch):
    """The first execution comes up empty (as if the part slipped out); the robot looks again,
    asks the predictor again on the new image, and succeeds: a second-try success only."""
    real_execute, calls, seen = SimRobot.execute, [], []

    def first_one_empty(self, plan, on_frame=None, from_current=False):
        calls.append(from_current)
        return Execution(()) if len(calls) == 1 else real_execute(self, plan, on_frame, from_current)

    monkeypatch.setattr(trial_module.SimRobot, "execute", first_one_empty)
    oracle = OraclePredictor(0)

    def predictor(obs):  # the oracle's grasps, without its no-second-look flag
        seen.append((obs.rgb.astype(float), obs.scene.instance_seg))
        return oracle(obs)

    # A knife: the oracle's grasp on it holds (with the dense labels, its draw on hammer_00 is near
    # the handle's end, where the heavy head slips out: a real failure, not this test's subject).
    runner = TrialRunner(predictor, image_size=IMAGE, instances=("knife_00",))
    try:
        r = runner.run(3, 1, "light")
    finally:
        runner.close()
    assert r.strict.cause == NOT_HELD and not r.success
    assert r.stack.cause == NOT_HELD and not r.stack_success  # the same plan: not executed twice
    assert r.retry is not None and r.retry.success and r.retry_success
    assert calls == [False, True]  # the second try starts from the world as the first left it
    # It looked again: a new image of the same, untouched scene (the knife has settled a little more).
    (rgb0, seg0), (rgb1, seg1) = seen
    assert np.mean(np.abs(rgb1 - rgb0)) < 1.0 and np.mean(seg1 == seg0) > 0.99
    plain = TrialRunner(OraclePredictor(0), image_size=IMAGE, instances=("knife_00",))
    assert not plain.second_try  # the oracle's labels describe the first layout only
    plain.close()


@pytest.mark.slow  # simulated trials, ~28 s
def test_oracle_succeeds_on_single_object_trials(gen):
    """The robot side alone (transforms, planning, physics): with ground-truth grasps that pass the
    physical label check, >= 95 % of single-object trials (random pose, camera jitter) succeed."""
    checker = GraspLabelChecker(generator=gen)
    runner = TrialRunner(OraclePredictor(0), image_size=IMAGE, instances=POOL, label_filter=checker.filter_scene)
    try:
        results = [runner.run(seed, 1, "light") for seed in range(ORACLE_TRIALS)]
    finally:
        runner.close()
    failures = [(r.instance_ids, r.task, r.strict.failed_stage, r.strict.reason) for r in results if not r.success]
    assert len({r.instance_ids[0] for r in results}) >= 8  # the pool is actually used
    assert all(r.strict.perc for r in results)  # ground truth is always on the right part
    assert sum(r.success for r in results) >= MIN_ORACLE_SUCCESS * ORACLE_TRIALS, failures
    # The robot stack differs from the strict protocol only where the strict plan failed.
    assert all(r.stack_success for r in results if r.success) and all(r.retry is None for r in results)
