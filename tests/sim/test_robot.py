"""The robot, the wrist sensor and the controller, checked against physics."""

import numpy as np
import pytest

from lfdkit.sim import Command, CommandError, make_task
from lfdkit.sim.tasks.base import yaw_down

G = 9.81


def gripper_weight(task):
    """Weight (N) of everything below the wrist sensor, from the model's masses."""
    body = task.model.body("right_wrist_ft").id
    return task.model.body_subtreemass[body] * G


def test_sensor_is_in_a_child_body_of_the_hand():
    task = make_task("reach")
    task.reset(0)
    m = task.model
    site_body = m.site_bodyid[m.site("right_ft_site").id]
    assert m.body(m.body_parentid[site_body]).name == "right_hand"


def test_wrist_reads_the_hand_weight_in_free_air():
    task = make_task("reach")
    obs = task.reset(3)
    for _ in range(50):
        obs = task.step(Command())
    w = obs.wrench["right"]
    np.testing.assert_allclose(w[:3], [0.0, 0.0, gripper_weight(task)], atol=0.15)
    assert np.all(np.abs(w[3:]) < 0.05)


def test_force_axis_pushes_with_the_commanded_force():
    """z force-controlled 6 N down onto the table: the wrist reads weight - 6 N (world z)."""
    task = make_task("push")
    task.reset(0)
    p = task.observe().ee_pose["right"].copy()
    p[:3] = [0.45, 0.25, 0.1]
    for _ in range(150):
        task.step(Command(pose=p, gripper=0.0))
    ctl = ("position", "position", "force")
    for _ in range(300):
        obs = task.step(Command(pose=p, control=ctl, force=[0.0, 0.0, -6.0], gripper=0.0))
    w = obs.wrench["right"]
    assert obs.ee_pose["right"][2] < 0.04          # it went down to the table
    assert abs(w[2] - (gripper_weight(task) - 6.0)) < 0.6
    np.testing.assert_allclose(obs.ee_pose["right"][:2], p[:2], atol=0.01)


def test_position_control_reaches_target_and_orientation():
    task = make_task("reach")
    task.reset(1)
    target = np.r_[0.5, -0.15, 0.2, yaw_down(0.4)]
    for _ in range(300):
        obs = task.step(Command(pose=target))
    np.testing.assert_allclose(obs.ee_pose["right"][:3], target[:3], atol=0.003)
    assert abs(abs(np.dot(obs.ee_pose["right"][3:], target[3:])) - 1.0) < 1e-3


def _state(task):
    d = task.data
    return (d.qpos.copy(), d.qvel.copy(), d.time, d.ctrl.copy(),
            {k: dict(v) for k, v in task._target.items()})


@pytest.mark.parametrize("cmd,match", [
    (Command(pose=[np.nan, 0, 0.2, 0, 1, 0, 0]), "not finite"),
    (Command(pose=[0.5, 0, 0.2, 0, 1, 0, 0], frame="table_leg"), "unknown frame"),
    (Command(pose=[0.5, 0, 0.2]), "expected 7"),
    (Command(gripper=1.5), "outside"),
    (Command(force=[0, 0, np.inf]), "not finite"),
    (Command(control=("position", "torque", "force")), "control"),
    (Command(arm="left"), "unknown arm"),
])
def test_bad_command_raises_and_changes_nothing(cmd, match):
    task = make_task("push")
    task.reset(0)
    task.step(Command(gripper=0.5))
    before = _state(task)
    with pytest.raises(CommandError, match=match):
        task.step(cmd)
    after = _state(task)
    for a, b in zip(before[:4], after[:4], strict=True):
        np.testing.assert_array_equal(a, b)
    for arm in before[4]:
        for key, val in before[4][arm].items():
            np.testing.assert_array_equal(val, after[4][arm][key])


def test_step_before_reset_is_a_clear_error():
    from lfdkit.errors import LfdkitError

    with pytest.raises(LfdkitError, match="reset"):
        make_task("reach").step(Command())
