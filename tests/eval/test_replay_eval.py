"""The whole loop on the simulator: teach reach, learn, replay on new layouts."""

import numpy as np
import pytest

from lfdkit.eval.replay import evaluate_skill, trial_seeds, wilson_interval
from lfdkit.structure.learn import learn_sequence_graph

pytest.importorskip("mujoco")


@pytest.fixture(scope="module")
def reach_skill():
    from lfdkit.sim import teach

    demos = []
    for seed in range(3):
        demo, ok = teach("reach", seed)
        assert ok
        demo.name = f"demo_{seed}"
        demos.append(demo)
    return learn_sequence_graph(demos, k_range=(1, 3), n_restarts=1, random_state=0)


def test_wilson_interval_against_known_values():
    lo, hi = wilson_interval(10, 10)
    assert np.isclose(lo, 0.7225, atol=1e-4) and hi == 1.0
    lo, hi = wilson_interval(5, 10)
    assert np.isclose(lo, 0.2366, atol=1e-4) and np.isclose(hi, 0.7634, atol=1e-4)


def test_trial_seeds_avoid_the_demonstrations(reach_skill):
    seeds = trial_seeds(reach_skill, 5, 0)
    assert seeds == [3, 4, 5, 6, 7]


def test_workers_give_the_serial_results(reach_skill):
    serial = evaluate_skill(reach_skill, 2, seed=200, workers=1, max_seconds=8.0)
    parallel = evaluate_skill(reach_skill, 2, seed=200, workers=2, max_seconds=8.0)
    strip = [{k: v for k, v in r.items() if k != "seconds"} for r in serial["per_trial"]]
    assert strip == [{k: v for k, v in r.items() if k != "seconds"}
                     for r in parallel["per_trial"]]
    assert serial["successes"] == parallel["successes"]
    assert set(serial) >= {"task", "trials", "successes", "success_rate", "ci95", "failures"}
