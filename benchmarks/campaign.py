"""Campaign rows: the wall time of ``sitl sweep`` on the machine's cores (issue 13's speed).

* the 20-seed field experiment campaign (configs/campaigns/field-experiment-seeds.yaml: 20 runs
  of the 300 s mission) on a local pool of one worker process per core, from loading the
  campaign to campaign.json and its figures written; the target is 4 minutes on the 2-core
  machine. The campaign's pass rate goes to the notes (what the runs showed, not a speed).

* the same campaign on a Dask distributed cluster on loopback (issue 19): ``dask scheduler`` and
  two ``dask worker`` processes of one thread each, started here as a user would start them;
  timed from the campaign's load to campaign.json written, the cluster's start-up (about 5 s)
  left out and reported in the notes. The same 4-minute target: the cluster is the engine
  for campaigns that outgrow one machine, and on this one it should cost little over the pool.

``--quick`` runs 2 seeds of 60 s each, rows without a target (pool start-up does not scale
with the runs, so no full-campaign figure is made from it).
"""

from __future__ import annotations

import os
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from benchmarks.common import Context, Row, at_most
from sitl.dask_cluster import loopback_cluster

ROOT = Path(__file__).resolve().parent.parent
CAMPAIGN = ROOT / "configs" / "campaigns" / "field-experiment-seeds.yaml"
TARGET_S = 240.0


def _campaign(ctx: Context):
    """The campaign file as the run measures it (2 short seeds with ``--quick``), its full run
    count and its simulated seconds per run."""
    from sitl.campaign import Variant, load_campaign
    from sitl.world import load_scenario

    campaign = load_campaign(CAMPAIGN)
    full_runs = len(campaign.seeds) * len(campaign.variants)
    if ctx.quick:
        short = {"duration_s": 60.0}
        campaign = replace(campaign, seeds=campaign.seeds[:2],
                           variants=tuple(Variant(v.name, {**v.patch, **short})
                                          for v in campaign.variants))
    first = campaign.variants[0].patch
    simulated = float(load_scenario(campaign.scenario, first or None).duration_s)
    return campaign, full_runs, simulated


def field_experiment_campaign(ctx: Context, engine: str = "pool") -> list[Row]:
    """The campaign's wall time on a local pool (``engine`` "pool") or a loopback Dask
    cluster ("dask") of one worker per core."""
    import io

    from sitl.sweep import run_campaign

    workers = os.cpu_count() or 1
    with tempfile.TemporaryDirectory(prefix="bench-campaign-") as d:
        if engine == "dask":
            t_up = time.perf_counter()
            with loopback_cluster(workers, Path(d)) as address:
                up = time.perf_counter() - t_up
                t0 = time.perf_counter()
                campaign, full_runs, simulated = _campaign(ctx)
                doc = run_campaign(campaign, Path(d), scheduler=address, stream=io.StringIO())
                wall = time.perf_counter() - t0
            where = f"Dask cluster of {workers} workers on loopback"
            ctx.notes.append(f"campaign: the Dask cluster ({workers} workers) took {up:.1f} s "
                             "to start (not in the row)")
        else:
            t0 = time.perf_counter()
            campaign, full_runs, simulated = _campaign(ctx)
            doc = run_campaign(campaign, Path(d), workers=workers, stream=io.StringIO())
            wall = time.perf_counter() - t0
            where = f"local pool of {workers}"
    runs = len(campaign.seeds) * len(campaign.variants)
    s = doc["summary"]
    walls = [r["wall_seconds"] for r in doc["runs"] if r["wall_seconds"] is not None]
    ci = s["pass_rate_ci95"]
    ctx.notes.append(f"campaign: {campaign.name}: {s['passed']}/{s['runs']} runs passed "
                     f"(Wilson 95 % [{ci[0]:.2f}, {ci[1]:.2f}]), {doc['engine']}; a run took "
                     f"{min(walls):.1f}-{max(walls):.1f} s wall in its worker")
    if ctx.quick:
        return [Row(f"campaign: field experiment, {runs} seeds x {simulated:g} s (quick), "
                    f"{where}", "s wall", wall)]
    return [Row(f"campaign: field experiment, {full_runs} seeds x {simulated:g} s, {where}",
                "s wall", wall, None, None, None, f"<= {TARGET_S:g} s",
                at_most(wall, TARGET_S))]


def run(ctx: Context) -> list[Row]:
    """The campaign rows (see the module docstring)."""
    return field_experiment_campaign(ctx) + field_experiment_campaign(ctx, "dask")
