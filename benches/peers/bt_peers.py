#!/usr/bin/env python3
"""Tick overhead of BehaviorTree.CPP 4 and py_trees on the tree `cargo bench --bench bt` ticks.

The tree (1,016 nodes, every node ticked on every tick): a root sequence over 10 groups; even
groups are a sequence of 10 sequences of 9 succeeding leaves, odd groups a force-success over a
fallback of 10 fallbacks of 9 failing leaves.

Peers are installed in a venv, never as project dependencies:
    python3 -m venv /tmp/peers && /tmp/peers/bin/pip install behaviortreepy py_trees
    /tmp/peers/bin/python benches/peers/bt_peers.py
behaviortreepy binds BehaviorTree.CPP 4; one Python call ticks the whole tree in C++, so the
binding's cost (~1 us a call) is spread over 1,016 nodes.
"""
import statistics
import time
from importlib.metadata import version

N_NODES = 1 + 10 + 5 + 100 + 900


def btcpp_xml():
    out = ['<root BTCPP_format="4" main_tree_to_execute="bench"><BehaviorTree ID="bench"><Sequence>']
    for g in range(10):
        if g % 2 == 0:
            out.append("<Sequence>")
            for _ in range(10):
                out.append("<Sequence>" + "<AlwaysSuccess/>" * 9 + "</Sequence>")
            out.append("</Sequence>")
        else:
            out.append("<ForceSuccess><Fallback>")
            for _ in range(10):
                out.append("<Fallback>" + "<AlwaysFailure/>" * 9 + "</Fallback>")
            out.append("</Fallback></ForceSuccess>")
    out.append("</Sequence></BehaviorTree></root>")
    return "".join(out)


def bench(tick, label, ticks, batches=15):
    for _ in range(ticks):
        tick()
    samples = []
    for _ in range(batches):
        t = time.perf_counter()
        for _ in range(ticks):
            tick()
        samples.append((time.perf_counter() - t) * 1e9 / (ticks * N_NODES))
    print(f"{label}: {statistics.median(samples):.1f} ns per node tick ({N_NODES} nodes)")


def btcpp():
    import behaviortreepy as bt

    factory = bt.BehaviorTreeFactory()
    tree = factory.create_tree_from_text(btcpp_xml())
    status = tree.tick_exactly_once()
    assert str(status).upper().endswith("SUCCESS"), status
    bench(tree.tick_exactly_once, f"BehaviorTree.CPP 4 (behaviortreepy {version('behaviortreepy')})", 2000)


def pytrees():
    import py_trees as pt
    from py_trees.common import Status

    def leaves(cls):
        return [cls(name="l") for _ in range(9)]

    groups = []
    for g in range(10):
        if g % 2 == 0:
            s = pt.composites.Sequence(name="g", memory=True)
            s.add_children([
                pt.composites.Sequence(name="s", memory=True, children=leaves(pt.behaviours.Success))
                for _ in range(10)
            ])
            groups.append(s)
        else:
            f = pt.composites.Selector(name="f", memory=False)
            f.add_children([
                pt.composites.Selector(name="f", memory=False, children=leaves(pt.behaviours.Failure))
                for _ in range(10)
            ])
            groups.append(pt.decorators.FailureIsSuccess(name="fs", child=f))
    root = pt.composites.Sequence(name="root", memory=True, children=groups)
    tree = pt.trees.BehaviourTree(root)
    tree.tick()
    assert root.status == Status.SUCCESS, root.status
    bench(tree.tick, f"py_trees {version('py_trees')}", 20, batches=7)


if __name__ == "__main__":
    btcpp()
    pytrees()
