import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import h5py
import numpy as np
import pytest

from lfdkit.cli import main
from lfdkit.data import DemoError, Demonstration, DemoStore, SchemaError, Segment, load
from lfdkit.data.journal import JournaledFile, journal_path, rollback
from lfdkit.data.synthetic import pick_and_place


def small_demo(seed=0, n=50):
    rng = np.random.default_rng(seed)
    pose = np.tile([0.4, 0.0, 0.3, 1.0, 0.0, 0.0, 0.0], (n, 1))
    pose[:, :3] += rng.normal(0, 0.01, (n, 3))
    return Demonstration.from_arrays(
        np.arange(n) * 0.01, {"ee_pose/right": pose, "gripper/right": rng.uniform(0, 1, n),
                              "joints": rng.normal(size=(n, 7))},
        task="reach", seed=seed, source="teacher",
        annotations=[Segment(0, n // 2, "a", "world"), Segment(n // 2, n, "b", "world")])


def assert_same(a, b):
    assert np.array_equal(a.t, b.t)
    assert a.channels.keys() == b.channels.keys()
    for k in a.channels:
        assert np.array_equal(a.channels[k], b.channels[k]), k
    assert a.annotations == b.annotations and a.events == b.events and a.frames == b.frames
    assert a.meta == b.meta


def test_round_trip(tmp_path):
    path = tmp_path / "d.h5"
    demos = [pick_and_place(i) for i in range(3)]
    store = DemoStore(path)
    assert store.extend(demos) == ["demo_0", "demo_1", "demo_2"]
    back = load(path)
    assert len(back) == 3
    for a, b in zip(demos, back, strict=True):
        assert_same(a, b)
    with h5py.File(path, "r") as f:
        assert f.attrs["lfdkit_schema"] == 1
        assert f["data/demo_1/obs/ee_pose/right"].shape[1] == 7


def hand_written(path, nan_at=None):
    """A file written with plain h5py in the documented layout."""
    n = 40
    pose = np.tile([0.1, 0.2, 0.3, 1.0, 0.0, 0.0, 0.0], (n, 1))
    if nan_at is not None:
        pose[nan_at, 1] = np.nan
    with h5py.File(path, "w") as f:
        f.attrs["lfdkit_schema"] = 1
        f.attrs["created_by"] = "hand"
        for k in range(2):
            g = f.create_group(f"data/demo_{k}")
            g.attrs["task"] = "reach"
            g.attrs["seed"] = k
            g.attrs["source"] = "human"
            g.attrs["annotations"] = json.dumps(
                {"truth": [{"start": 0, "end": n, "label": "reach", "frame": "world"}]})
            g.attrs["events"] = "[]"
            g["t"] = np.arange(n) / 100.0
            g["obs/ee_pose/right"] = pose
            g["obs/gripper/right"] = np.ones((n, 1))
            g["obs/wrench/right"] = np.zeros((n, 6))
            g["obs/objects/cube"] = pose


def test_cli_reads_hand_written_file(tmp_path, capsys):
    path = tmp_path / "hand.h5"
    hand_written(path)
    assert main(["info", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["demos"] == 2 and info["arms"] == ["right"] and info["objects"] == ["cube"]
    assert info["per_demo"][0]["steps"] == 40 and info["per_demo"][1]["annotations"] == {
        "truth": 1}
    assert main(["validate", str(path)]) == 0


def test_cli_validate_names_demo_channel_index(tmp_path, capsys):
    path = tmp_path / "bad.h5"
    hand_written(path, nan_at=5)
    assert main(["validate", str(path)]) == 1
    err = capsys.readouterr().err
    assert "demo_0" in err and "obs" not in err.split("channel")[0]
    assert "channel 'ee_pose/right'" in err and "index 5" in err
    assert "Traceback" not in err
    assert main(["validate", str(path), "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert (out["demo"], out["channel"], out["index"]) == ("demo_0", "ee_pose/right", 5)


def test_newer_schema_is_refused(tmp_path):
    path = tmp_path / "new.h5"
    with h5py.File(path, "w") as f:
        f.attrs["lfdkit_schema"] = 99
        f.create_group("data")
    with pytest.raises(SchemaError, match="schema 99 is newer"):
        DemoStore(path)


def test_not_hdf5(tmp_path):
    path = tmp_path / "x.h5"
    path.write_text("hello")
    with pytest.raises(DemoError, match="not a readable HDF5"):
        DemoStore(path)


def test_invalid_demo_is_not_appended(tmp_path):
    store = DemoStore(tmp_path / "d.h5")
    store.append(small_demo())
    bad = small_demo(1)
    bad.channels["joints"][3, 2] = np.inf
    with pytest.raises(DemoError, match="index 3"):
        store.append(bad)
    assert len(store) == 1


def test_annotations_never_overwrite_truth(tmp_path):
    store = DemoStore(tmp_path / "d.h5")
    store.append(small_demo())
    segs = [Segment(0, 10, 0), Segment(10, 50, 1)]
    store.write_annotations(0, "zvc", segs)
    d = store.read(0)
    assert d.annotations["zvc"] == segs and len(d.truth) == 2
    with pytest.raises(DemoError, match="ground truth"):
        store.write_annotations(0, "truth", segs)


def test_journal_rollback_restores_exact_bytes(tmp_path):
    path = tmp_path / "f.bin"
    original = os.urandom(3 * 4096 + 100)
    path.write_bytes(original)
    jf = JournaledFile(path)
    jf.seek(10)
    jf.write(b"x" * 5000)      # overwrites pages 0 and 1
    jf.seek(len(original) + 50)
    jf.write(b"tail")          # grows the file
    jf.truncate(4096 * 2 + 7)  # and shrinks it below the original size
    jf.flush()
    assert path.read_bytes() != original
    assert os.path.exists(journal_path(path))
    # simulate a crash: the handles go away without a commit
    jf._f.close()
    jf._j.close()
    assert rollback(path)
    assert path.read_bytes() == original
    assert not os.path.exists(journal_path(path))


def test_torn_journal_header_is_discarded(tmp_path):
    path = tmp_path / "f.bin"
    path.write_bytes(b"abc")
    with open(journal_path(path), "wb") as fh:
        fh.write(b"LFD")
    assert rollback(path) and path.read_bytes() == b"abc"


CHILD = textwrap.dedent("""
    import os, sys
    import numpy as np
    from lfdkit.data import Demonstration, DemoStore
    from lfdkit.data import journal
    mode, path = sys.argv[1], sys.argv[2]
    if mode == "exit-after":
        limit = int(sys.argv[3])
        orig = journal.JournaledFile.write
        count = [0]
        def write(self, b):
            count[0] += 1
            if count[0] > limit:
                os._exit(9)          # die mid-append, like SIGKILL
            return orig(self, b)
        journal.JournaledFile.write = write
        n = 3000
    else:
        n = int(sys.argv[3])
    pose = np.tile([0.4, 0.0, 0.3, 1.0, 0.0, 0.0, 0.0], (n, 1))
    demo = Demonstration.from_arrays(np.arange(n) * 0.01, {
        "ee_pose/right": pose, "joints": np.random.default_rng(0).normal(size=(n, 40))})
    store = DemoStore(path)
    print("appending", flush=True)
    store.append(demo)
    print("done", flush=True)
""")


def run_child(*args, **kw):
    return subprocess.Popen([sys.executable, "-c", CHILD, *map(str, args)],
                            stdout=subprocess.PIPE, text=True, **kw)


@pytest.mark.parametrize("limit", [0, 1, 3, 10, 40])
def test_writer_dying_at_any_write_leaves_earlier_demos(tmp_path, limit):
    path = tmp_path / "d.h5"
    demos = [small_demo(i) for i in range(3)]
    DemoStore(path).extend(demos)
    child = run_child("exit-after", path, limit)
    child.communicate(timeout=120)
    assert child.returncode == 9
    store = DemoStore(path)            # rolls the interrupted append back
    assert not os.path.exists(journal_path(path))
    assert len(store) == 3
    for a, b in zip(demos, store, strict=True):
        assert_same(a, b)
    store.append(small_demo(9))        # and the file is still writable
    assert store.names()[-1] == "demo_3"


def test_sigkill_during_large_append(tmp_path):
    path = tmp_path / "d.h5"
    demos = [small_demo(i) for i in range(3)]
    DemoStore(path).extend(demos)
    child = run_child("size", path, 1_500_000)  # ~500 MB of joints: seconds to write
    assert child.stdout.readline().strip() == "appending"
    deadline = time.time() + 60
    while not os.path.exists(journal_path(path)) and time.time() < deadline:
        time.sleep(0.01)
    time.sleep(0.5)
    child.send_signal(signal.SIGKILL)
    child.wait(timeout=60)
    child.stdout.close()
    assert child.returncode == -signal.SIGKILL
    assert os.path.exists(journal_path(path)), "the writer finished before it was killed"
    store = DemoStore(path)
    assert len(store) == 3
    for a, b in zip(demos, store, strict=True):
        assert_same(a, b)


def test_two_processes_appending_at_once(tmp_path):
    path = tmp_path / "d.h5"
    DemoStore(path).append(small_demo())
    children = [run_child("size", path, 20_000) for _ in range(4)]
    for c in children:
        c.communicate(timeout=120)
        assert c.returncode == 0
    store = DemoStore(path)
    assert store.names() == [f"demo_{k}" for k in range(5)]
    for d in store:
        d.validate()
