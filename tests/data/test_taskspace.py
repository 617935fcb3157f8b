import numpy as np
from scipy.spatial.transform import Rotation

from lfdkit.data import Demonstration, Frame, project


def demo_with_rotated_box():
    n = 30
    rng = np.random.default_rng(3)
    p = rng.normal(size=(n, 3))
    q = Rotation.random(n, random_state=4).as_quat(scalar_first=True)
    box_r = Rotation.from_euler("z", 90, degrees=True)
    box = np.tile(np.concatenate([[1.0, 2.0, 0.0], box_r.as_quat(scalar_first=True)]), (n, 1))
    wrench = rng.normal(size=(n, 6))
    return Demonstration.from_arrays(
        np.arange(n) * 0.01,
        {"ee_pose/right": np.concatenate([p, q], 1), "objects/box": box,
         "wrench/right": wrench, "gripper/right": np.full(n, 0.5)},
        frames=[Frame("axis", "cylindrical", "box")]), box_r


def test_position_orientation_wrench_in_object_frame_by_hand():
    demo, box_r = demo_with_rotated_box()
    ts = project(demo)
    assert ts.frames == ["world", "box", "axis"]
    p = demo.channels["ee_pose/right"][:, :3]
    # by hand: R^T (p - o)
    expect = box_r.inv().apply(p - np.array([1.0, 2.0, 0.0]))
    assert np.allclose(ts.position["right"]["box"], expect, atol=1e-12)
    assert np.allclose(ts.position["right"]["world"], p)
    f = demo.channels["wrench/right"][:, :3]
    assert np.allclose(ts.wrench["right"]["box"][:, :3], box_r.inv().apply(f), atol=1e-12)
    q = Rotation.from_quat(demo.channels["ee_pose/right"][:, 3:], scalar_first=True)
    rel = Rotation.from_quat(ts.orientation["right"]["box"], scalar_first=True)
    assert np.allclose((box_r * rel).as_matrix(), q.as_matrix(), atol=1e-12)
    assert np.all(np.sum(ts.orientation["right"]["box"][1:] * ts.orientation["right"]["box"][:-1],
                         axis=1) >= 0)
    assert ts.hand["right"].shape == (30, 1)


def test_cylindrical_frame_coordinates():
    demo, box_r = demo_with_rotated_box()
    ts = project(demo)
    local = ts.position["right"]["box"]
    cyl = ts.position["right"]["axis"]
    assert np.allclose(cyl[:, 0], np.hypot(local[:, 0], local[:, 1]))
    assert np.allclose(cyl[:, 2], local[:, 2])
    assert np.allclose(np.cos(cyl[:, 1]) * cyl[:, 0], local[:, 0])
    # the force splits into radial/tangential/axial with the same norm
    fc = ts.wrench["right"]["axis"][:, :3]
    fl = ts.wrench["right"]["box"][:, :3]
    assert np.allclose(np.linalg.norm(fc, axis=1), np.linalg.norm(fl, axis=1))
    radial_dir = local[:, :2] / cyl[:, :1]
    assert np.allclose(fc[:, 0], np.sum(radial_dir * fl[:, :2], axis=1))


def test_features_concatenate():
    demo, _ = demo_with_rotated_box()
    x = project(demo).features("right")
    assert x.shape == (30, 3 * 3 + 3 * 4 + 6 + 1)
