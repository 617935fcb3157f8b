"""The Mocap6 loader (skipped when the data are absent)."""

from pathlib import Path

import numpy as np
import pytest

from lfdkit.data.mocap6 import load_mocap6
from lfdkit.errors import LfdkitError
from lfdkit.segment.metrics import labels_from_segments

MOCAP6 = Path(__file__).resolve().parents[3] / "shared" / "data" / "mocap6"
needs_data = pytest.mark.skipif(not MOCAP6.is_dir(),
                                reason=f"Mocap6 data not found at {MOCAP6} (see issue 8)")


@needs_data
def test_loads_six_sequences_with_truth():
    demos = load_mocap6(MOCAP6)
    assert [d.name for d in demos] == ["13_29", "13_30", "13_31", "14_06", "14_14", "14_20"]
    assert sum(len(d) for d in demos) == 2064
    assert all(d.channels["joints"].shape[1] == 12 for d in demos)
    labels = np.concatenate([labels_from_segments(d.truth, len(d)) for d in demos])
    assert not np.any(labels == -1)
    assert len(set(labels.tolist())) == 12
    assert demos[0].t[1] == pytest.approx(0.1)


def test_missing_directory_is_a_clear_error(tmp_path):
    with pytest.raises(LfdkitError, match="no Mocap6 directory"):
        load_mocap6(tmp_path / "nope")
    with pytest.raises(LfdkitError, match="no <subject>_<trial>.dat"):
        load_mocap6(tmp_path)
    (tmp_path / "01_01.dat").write_text("1 2\n3 4\n")
    (tmp_path / "zTrue_seq1.dat").write_text("1 1 1\n")
    with pytest.raises(LfdkitError, match="3 labels for 2 frames"):
        load_mocap6(tmp_path)
