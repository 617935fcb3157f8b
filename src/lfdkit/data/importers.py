"""Importers: robomimic HDF5 files and CSV files into :class:`Demonstration` objects.

robomimic (Mandlekar et al. 2021) stores ``/data/demo_<k>/obs/<key>`` with
``robot0_eef_pos (T, 3)``, ``robot0_eef_quat (T, 4)`` in **(x, y, z, w)** order,
``robot0_gripper_qpos (T, 2)`` finger positions and object observations, either as
``<name>_pos`` / ``<name>_quat`` keys or packed in one flat ``object`` array. It records no
timestamps: samples are ``1 / hz`` apart.

CSV: one file per demo, a header row, a ``t`` column in seconds, and one column per channel
component named ``<channel>.<component>``, the component a 0-based index or its conventional
name (``x y z qw qx qy qz`` for poses, ``fx fy fz tx ty tz`` for wrenches); a width-1 channel
may be a bare ``<channel>`` column. :func:`write_csv` writes that format.
"""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Mapping

import h5py
import numpy as np

from lfdkit.data import transforms as tf
from lfdkit.data.demonstration import CHANNEL_WIDTHS, Demonstration
from lfdkit.data.demoset import DemoSet
from lfdkit.data.errors import DemoError
from lfdkit.data.store import _demo_index

__all__ = ["COMPONENT_NAMES", "read_csv", "read_robomimic", "write_csv"]

COMPONENT_NAMES = {
    "ee_pose": ("x", "y", "z", "qw", "qx", "qy", "qz"),
    "objects": ("x", "y", "z", "qw", "qx", "qy", "qz"),
    "wrench": ("fx", "fy", "fz", "tx", "ty", "tz"),
    "gripper": ("opening",),
}


def read_robomimic(
    path: str | os.PathLike,
    *,
    arm: str = "right",
    hz: float = 20.0,
    gripper_max: float = 0.08,
    object_layout: Mapping[str, int] | None = None,
    task: str | None = None,
) -> DemoSet:
    """Read a robomimic HDF5 file.

    Parameters
    ----------
    arm : the name given to robot0's arm.
    hz : the control rate the data was recorded at (robomimic's default is 20 Hz).
    gripper_max : finger separation (m) that maps to opening 1; opening = (q0 - q1) / gripper_max.
    object_layout : for a flat ``object`` observation, object name -> column where its
        position (3) and quaternion (4, x y z w) start.
    task : the task name; default: ``env_name`` from the file's ``env_args``.
    """
    path = os.fspath(path)
    try:
        f = h5py.File(path, "r", locking=False)
    except OSError as err:
        raise DemoError(f"not a readable HDF5 file ({err})", file=path) from None
    demos = []
    with f:
        if "data" not in f:
            raise DemoError("not a robomimic file (no /data group)", file=path)
        if task is None and "env_args" in f["data"].attrs:
            try:
                task = json.loads(f["data"].attrs["env_args"]).get("env_name")
            except ValueError:
                task = None
        for name in sorted(f["data"].keys(), key=lambda n: (_demo_index(n), n)):
            g = f["data"][name]
            where = {"file": path, "demo": name}
            if "obs" not in g:
                raise DemoError("no 'obs' group", **where)
            obs = g["obs"]
            for key in ("robot0_eef_pos", "robot0_eef_quat"):
                if key not in obs:
                    raise DemoError(f"missing robomimic key 'obs/{key}'", **where)
            pos = np.asarray(obs["robot0_eef_pos"][()], dtype=float)
            quat = np.asarray(obs["robot0_eef_quat"][()], dtype=float)
            n = pos.shape[0]
            channels = {f"ee_pose/{arm}": np.concatenate(
                [pos, tf.quat_continuity(tf.quat_xyzw_to_wxyz(quat))], axis=1)}
            if "robot0_gripper_qpos" in obs:
                q = np.asarray(obs["robot0_gripper_qpos"][()], dtype=float)
                sep = q[:, 0] - q[:, 1] if q.shape[1] >= 2 else 2 * q[:, 0]
                channels[f"gripper/{arm}"] = np.clip(np.abs(sep) / gripper_max, 0.0, 1.0)[:, None]
            if "robot0_joint_pos" in obs:
                channels["joints"] = np.asarray(obs["robot0_joint_pos"][()], dtype=float)
            for key in obs:
                if key.endswith("_pos") and not key.startswith("robot"):
                    obj = key[: -len("_pos")]
                    if f"{obj}_quat" in obs:
                        oq = tf.quat_xyzw_to_wxyz(np.asarray(obs[f"{obj}_quat"][()], dtype=float))
                        channels[f"objects/{obj}"] = np.concatenate(
                            [np.asarray(obs[key][()], dtype=float), oq], axis=1)
            if object_layout:
                if "object" not in obs:
                    raise DemoError("object_layout given but there is no 'obs/object'", **where)
                flat = np.asarray(obs["object"][()], dtype=float)
                for obj, col in object_layout.items():
                    if col + 7 > flat.shape[1]:
                        raise DemoError(f"object {obj!r} at column {col} needs 7 columns; "
                                        f"'obs/object' has {flat.shape[1]}", **where)
                    channels[f"objects/{obj}"] = np.concatenate(
                        [flat[:, col:col + 3], tf.quat_xyzw_to_wxyz(flat[:, col + 3:col + 7])],
                        axis=1)
            for cname in channels:
                if cname.startswith("objects/"):
                    channels[cname][:, 3:] = tf.quat_continuity(channels[cname][:, 3:])
            demo = Demonstration(np.arange(n) / hz, channels, meta={
                "source": "import", "imported_from": "robomimic", **({"task": task} if task
                                                                     else {})}, name=name)
            demos.append(demo.validate(file=path))
    return DemoSet(demos)


def _column_index(channel: str, comp: str) -> int:
    if comp.isdigit():
        return int(comp)
    names = COMPONENT_NAMES.get(channel.split("/", 1)[0], ())
    if comp not in names:
        raise KeyError(comp)
    return names.index(comp)


def read_csv(path: str | os.PathLike, *, task: str | None = None, source: str = "import",
             name: str | None = None) -> Demonstration:
    """Read one demo from a CSV file (format in the module docstring)."""
    path = os.fspath(path)
    name = name or os.path.splitext(os.path.basename(path))[0]
    where = {"file": path, "demo": name}
    try:
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
    except OSError as err:
        raise DemoError(f"cannot read ({err.strerror})", **where) from None
    if not rows:
        raise DemoError("empty CSV file", **where)
    header = [h.strip() for h in rows[0]]
    if "t" not in header:
        raise DemoError("no 't' column", **where)
    body = rows[1:]
    values = np.empty((len(body), len(header)))
    for i, row in enumerate(body):
        if len(row) != len(header):
            raise DemoError(f"row has {len(row)} cells, header has {len(header)}",
                            index=i, channel="<row>", **where)
        for j, cell in enumerate(row):
            try:
                values[i, j] = float(cell)
            except ValueError:
                raise DemoError(f"cell {cell!r} is not a number", channel=header[j], index=i,
                                **where) from None
    columns: dict[str, dict[int, int]] = {}
    for j, h in enumerate(header):
        if h == "t":
            continue
        channel, _, comp = h.rpartition(".") if "." in h else (h, "", "0")
        try:
            k = _column_index(channel, comp)
        except KeyError:
            raise DemoError(f"unknown component {comp!r} of channel {channel!r}",
                            channel=h, **where) from None
        columns.setdefault(channel, {})[k] = j
    channels = {}
    for channel, comps in columns.items():
        width = CHANNEL_WIDTHS.get(channel.split("/", 1)[0], max(comps) + 1)
        missing = sorted(set(range(width)) - set(comps))
        if missing:
            raise DemoError(f"missing component(s) {missing}", channel=channel, **where)
        channels[channel] = values[:, [comps[k] for k in range(width)]]
    demo = Demonstration(values[:, header.index("t")], channels,
                         meta={"source": source, **({"task": task} if task else {})}, name=name)
    return demo.validate(file=path)


def write_csv(demo: Demonstration, path: str | os.PathLike) -> None:
    """Write ``demo``'s timestamps and channels as CSV (annotations and events are not kept)."""
    header = ["t"]
    cols = [demo.t[:, None]]
    for cname in sorted(demo.channels):
        a = demo.channels[cname]
        names = COMPONENT_NAMES.get(cname.split("/", 1)[0])
        if names is not None and len(names) == a.shape[1]:
            header += [f"{cname}.{c}" for c in names]
        else:
            header += [f"{cname}.{k}" for k in range(a.shape[1])]
        cols.append(a)
    table = np.concatenate(cols, axis=1)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for row in table:
            w.writerow([repr(float(x)) for x in row])
