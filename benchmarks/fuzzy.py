"""Fuzzy rows: one 375-rule Sugeno evaluation and a batch of 1,000, against simpful.

The rule base is the roll/pitch controller of configs/fuzzy/maxi-joker.yaml (5 x 5 x 5 x 3 =
375 rules, uniform triangular partitions). The same rule base is built in simpful (zero-order
Sugeno, product AND: ``operators=["AND_PRODUCT"]``, one crisp consequent per rule), and the two
are checked to give the same outputs to 1e-9 on every sampled input, in the run.

simpful evaluates one input at a time in pure Python and is slow, so it is timed on a sample of
inputs; its per-evaluation median is the baseline of the single row and, times 1,000, of the batch
row (an extrapolation, named as such: simpful has no batch call).
"""

from __future__ import annotations

import contextlib
import io
import itertools
import math
from pathlib import Path

import numpy as np

from benchmarks.common import Context, Row, at_least, at_most, both, stats, time_calls
from companion.config.rule_base import load_rule_base
from companion.fuzzy.engine import SugenoFIS, Triangular

RULE_BASE = Path(__file__).resolve().parent.parent / "configs" / "fuzzy" / "maxi-joker.yaml"
CONTROLLER = "roll_pitch"


def simpful_system(fis: SugenoFIS):
    """The same rule base as a simpful ``FuzzySystem`` (inputs ``x0..``, output ``out``)."""
    import simpful

    with contextlib.redirect_stdout(io.StringIO()):
        fs = simpful.FuzzySystem(operators=["AND_PRODUCT"], show_banner=False, verbose=False)
    for j, var in enumerate(fis.inputs):
        sets = []
        for i, s in enumerate(var.sets):
            if not isinstance(s, Triangular):
                raise TypeError(f"only triangular sets are mirrored, got {type(s).__name__}")
            term = f"s{i}"
            if math.isinf(s.a):
                sets.append(simpful.FuzzySet(points=[[s.b, 1.0], [s.c, 0.0]], term=term))
            elif math.isinf(s.c):
                sets.append(simpful.FuzzySet(points=[[s.a, 0.0], [s.b, 1.0]], term=term))
            else:
                sets.append(simpful.TriangleFuzzySet(s.a, s.b, s.c, term=term))
        fs.add_linguistic_variable(f"x{j}", simpful.LinguisticVariable(
            sets, universe_of_discourse=[var.lo, var.hi]))
    rules = []
    for k, idx in enumerate(itertools.product(*(range(v.size) for v in fis.inputs))):
        fs.set_crisp_output_value(f"c{k}", float(fis.consequents[idx]))
        cond = " AND ".join(f"(x{j} IS s{i})" for j, i in enumerate(idx))
        rules.append(f"IF {cond} THEN (out IS c{k})")
    fs.add_rules(rules)
    return fs


def simpful_eval(fs, fis: SugenoFIS, x: np.ndarray) -> float:
    """simpful's output for ``x`` (clipped to the ranges first, as the project's engine does)."""
    for j, var in enumerate(fis.inputs):
        fs.set_variable(f"x{j}", float(min(max(x[j], var.lo), var.hi)), verbose=False)
    return float(fs.Sugeno_inference(["out"])["out"])


def inputs(fis: SugenoFIS, n: int, seed: int = 0) -> np.ndarray:
    """``n`` input vectors over 1.2 x each range (some beyond it, exercising the clipping)."""
    rng = np.random.default_rng(seed)
    lo = np.array([v.lo for v in fis.inputs])
    hi = np.array([v.hi for v in fis.inputs])
    mid, half = (lo + hi) / 2, (hi - lo) / 2
    return mid + rng.uniform(-1.2, 1.2, (n, len(fis.inputs))) * half


def run(ctx: Context) -> list[Row]:
    """The fuzzy rows (see the module docstring)."""
    fis = load_rule_base(RULE_BASE, CONTROLLER)
    fs = simpful_system(fis)
    sample = inputs(fis, ctx.pick(60, 15), seed=1)
    ours = np.array([fis.evaluate(x) for x in sample])
    with contextlib.redirect_stdout(io.StringIO()):
        theirs = np.array([simpful_eval(fs, fis, x) for x in sample])
        simpful_s = time_calls(lambda: simpful_eval(fs, fis, sample[0]), sample.shape[0],
                               warmup=1)
    err = float(np.max(np.abs(ours - theirs)))
    same = err <= 1e-9
    ctx.notes.append(f"fuzzy: {fis.rule_count} rules; project engine vs simpful max |difference| "
                     f"{err:.2e} on {sample.shape[0]} inputs{'' if same else ' (MISMATCH)'}")
    batch = inputs(fis, 1000, seed=2)
    batch_ref = np.array([fis.evaluate_general(x) for x in batch[:50]])
    same_batch = bool(np.max(np.abs(fis.evaluate(batch)[:50] - batch_ref)) <= 1e-9)
    base_one = float(np.median(simpful_s)) * 1e6
    xs = inputs(fis, 4096, seed=3)
    k = itertools.count()
    n = ctx.pick(20000, 3000)
    med, p99 = stats(time_calls(lambda: fis.evaluate(xs[next(k) % 4096]), n), 1e6)
    bmed, bp99 = stats(time_calls(lambda: fis.evaluate(batch), ctx.pick(500, 50)), 1e3)
    label = f"simpful (median of {sample.shape[0]} evaluations)"
    return [
        Row(f"fuzzy: one {fis.rule_count}-rule evaluation", "us", med, p99, label, base_one,
            "median <= 30 us and >= 300x simpful, same outputs",
            both(at_most(med, 30.0), at_least(base_one / med, 300.0), same)),
        Row("fuzzy: batch of 1,000 evaluations", "ms", bmed, bp99,
            "simpful x 1,000 (extrapolated per-evaluation time)", base_one * 1e-3 * 1000,
            "median <= 2 ms and >= 300x simpful, same outputs",
            both(at_most(bmed, 2.0), at_least(base_one / bmed, 300.0), same, same_batch)),
    ]
