import h5py
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from lfdkit.data import DemoError, read_csv, read_robomimic, write_csv
from lfdkit.data.synthetic import pick_and_place


def robomimic_file(path, n=30):
    rng = np.random.default_rng(0)
    rot = Rotation.random(n, random_state=1)
    with h5py.File(path, "w") as f:
        data = f.create_group("data")
        data.attrs["env_args"] = '{"env_name": "Lift", "type": 1}'
        for k in range(2):
            obs = data.create_group(f"demo_{k}/obs")
            obs["robot0_eef_pos"] = rng.normal(size=(n, 3))
            obs["robot0_eef_quat"] = rot.as_quat()  # x y z w
            obs["robot0_gripper_qpos"] = np.stack([np.full(n, 0.02), np.full(n, -0.02)], 1)
            obs["cube_pos"] = rng.normal(size=(n, 3))
            obs["cube_quat"] = rot.as_quat()
            obs["object"] = np.concatenate([np.ones((n, 3)), rot.as_quat(), np.zeros((n, 3))], 1)
    return rot


def test_robomimic_import_reorders_quaternions(tmp_path):
    path = tmp_path / "rm.hdf5"
    rot = robomimic_file(path)
    ds = read_robomimic(path, object_layout={"block": 0})
    assert len(ds) == 2 and ds.tasks == ["Lift"]
    d = ds[0]
    assert d.objects == ["block", "cube"] and d.arms == ["right"]
    q = d.channels["ee_pose/right"][:, 3:]
    back = Rotation.from_quat(q, scalar_first=True)
    assert np.allclose((back.inv() * rot).magnitude(), 0, atol=1e-9)
    assert np.allclose(d.channels["gripper/right"], 0.5)
    assert np.allclose(np.diff(d.t), 1 / 20)
    assert d.source == "import"


def test_robomimic_missing_key(tmp_path):
    path = tmp_path / "rm.hdf5"
    with h5py.File(path, "w") as f:
        f.create_group("data/demo_0/obs")["robot0_eef_pos"] = np.zeros((3, 3))
    with pytest.raises(DemoError, match="robot0_eef_quat") as err:
        read_robomimic(path)
    assert err.value.demo == "demo_0"


def test_csv_round_trip(tmp_path):
    demo = pick_and_place(4)
    path = tmp_path / "demo.csv"
    write_csv(demo, path)
    header = path.read_text().splitlines()[0].split(",")
    assert "ee_pose/right.qw" in header and "wrench/right.fz" in header
    back = read_csv(path, task="pick_and_place")
    assert np.array_equal(back.t, demo.t)
    for k, v in demo.channels.items():
        assert np.array_equal(back.channels[k], v), k


def test_csv_errors_name_cell(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("t,gripper/right\n0.0,1.0\n0.1,oops\n")
    with pytest.raises(DemoError, match="'oops' is not a number") as err:
        read_csv(path)
    assert (err.value.channel, err.value.index, err.value.demo) == ("gripper/right", 1, "bad")
    path.write_text("t,ee_pose/right.x,ee_pose/right.y\n0.0,1.0,2.0\n")
    with pytest.raises(DemoError, match="missing component"):
        read_csv(path)
    path.write_text("t,ee_pose/right.roll\n0.0,1.0\n")
    with pytest.raises(DemoError, match="unknown component 'roll'"):
        read_csv(path)
