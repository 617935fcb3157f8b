"""The light bulb end to end (Manschitz et al. 2020, Sec. 5.3): the learned sequence graph
loops, and turns a bulb more often than any demonstration did."""

from collections import Counter

from lfdkit.eval.manschitz import teach_demos
from lfdkit.eval.replay import replay_once
from lfdkit.structure import SequenceGraph
from lfdkit.structure.learn import learn_sequence_graph


def test_light_bulb_skill_loops_beyond_the_demonstrations():
    demos = teach_demos("light_bulb", 9, seed=0)
    skill = learn_sequence_graph(demos, task="light_bulb", k_range=(1, 15), n_restarts=2,
                                 random_state=0)
    g = SequenceGraph.from_dict(skill.structure)
    # the demonstrated visits per node, at most (a node visited once per unscrew cycle)
    most = Counter()
    for runs in g.visits_:
        for node, n in Counter(r[0] for r in runs).items():
            most[node] = max(most[node], n)
    assert max(most.values()) >= 2          # the graph has a loop
    # layout 10011 needs four turns of this skill's wrist (it turns less than the teacher)
    r = replay_once(skill, 10011)
    assert r.success, (r.reason, r.node_sequence())
    visits = Counter(r.node_sequence())
    assert any(visits[n] > most[n] for n in visits), (visits, most)
