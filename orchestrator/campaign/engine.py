"""Running a campaign on Dask distributed: the client side.

Dask does the scheduling; this module only prepares the points, submits one task per missing
point, journals each row as it arrives and builds the tables. The embedded cluster's workers
are threads of this process, each running its points in its own sandbox process
(:mod:`.cluster`); ``scheduler`` uses an existing cluster instead.
"""
from __future__ import annotations

import json
import os
import sys
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import InputError, RunError, UavcosimError
from . import table
from .cluster import DASHBOARD, ClusterStart
from .prepare import Prepared, prepare
from .progress import CampaignProgress
from .spec import Campaign, Point, load_campaign
from .worker import run_task

STATE = "campaign.json"
TABLE_EVERY_S = 30.0  # runs.parquet/csv are refreshed this often while running (the journal is per row)


@dataclass
class CampaignResult:
    campaign: Campaign
    out_dir: Path
    rows: list[dict[str, Any]]
    ran: int  # runs done by this invocation (the rest came from the journal)
    wall_time_s: float
    start_up_s: float  # cluster start and file shipping, before the first task could run
    tables: tuple[Path, Path]
    plots: list[Path] = field(default_factory=list)

    def counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for r in self.rows:
            out[r["status"]] = out.get(r["status"], 0) + 1
        return out


def _check_state(out_dir: Path, fingerprint: str, campaign: Campaign, n_points: int, resume: bool) -> None:
    """Refuse to mix two campaigns in one folder, or to resume a campaign whose design or files changed."""
    state_file = out_dir / STATE
    done = len(list((out_dir / table.JOURNAL).glob("*.json"))) if (out_dir / table.JOURNAL).is_dir() else 0
    if state_file.is_file():
        state = json.loads(state_file.read_text(encoding="utf-8"))
        if not resume and done:
            raise InputError(f"{out_dir}: holds campaign '{state.get('name')}' with {done} of {state.get('points')} runs done; "
                             "pass --resume to finish it, or --out for a new folder")
        if resume and state.get("fingerprint") != fingerprint and done:
            raise InputError(f"{out_dir}: --resume: the campaign there ({state.get('campaign')}) differs from {campaign.path} "
                             "(its design, a scenario file or an FMU changed since it started); its rows would not be comparable. "
                             "Use --out for a new folder")
    elif done:
        raise InputError(f"{out_dir}: has a journal of {done} runs but no {STATE}, so its campaign is unknown; "
                         "pass --out for a new folder")
    out_dir.mkdir(parents=True, exist_ok=True)
    state = {"name": campaign.name, "campaign": str(campaign.path), "fingerprint": fingerprint, "points": n_points,
             "swept": campaign.swept}
    tmp = out_dir / f".{STATE}.tmp"
    tmp.write_text(json.dumps(state, indent=2) + "\n", encoding="utf-8")
    os.replace(tmp, state_file)


def _row(point: Point, prepared: Prepared, reply: dict[str, Any]) -> dict[str, Any]:
    row: dict[str, Any] = {"run_id": point.run_id, "scenario": prepared.names[point.scenario]}
    row.update(point.values)
    for k in table.FIXED_AFTER:
        row[k] = reply.get(k)
    row["message"] = row["message"] or ""
    row.update(reply.get("metrics") or {})
    return row


def _failure_reply(exc: BaseException) -> dict[str, Any]:
    from distributed import KilledWorker

    if isinstance(exc, KilledWorker):
        return {"status": "crashed", "message": f"the Dask worker running this point died: {exc}"}
    return {"status": "failed", "message": f"{type(exc).__name__}: {exc}"}


def _keep_files(out_dir: Path, run_id: str, files: dict[str, bytes]) -> None:
    d = out_dir / "runs" / run_id
    d.mkdir(parents=True, exist_ok=True)
    for name, data in files.items():
        (d / name).write_bytes(data)


def run_campaign(path: Path | str, out_dir: Path | str | None = None, *, workers: int | None = None,
                 scheduler: str | None = None, resume: bool = False, fmu_dir=None, show_progress: bool = True,
                 make_plots: bool = True, stream=None, builder=None, dashboard: str | None = DASHBOARD) -> CampaignResult:
    """Run every missing point of the campaign file at ``path``; return the full table's rows.

    ``builder`` (an :data:`uavcosim.api.ComponentBuilder`) builds bare-named components; without
    one they must already be built in ``fmu_dir`` (the command passes ``cmd_build.cli_builder``).
    ``dashboard``: where the embedded cluster serves Dask's dashboard (host:port; None: nowhere);
    its address is printed on ``stream`` as the runs start."""
    stream = stream or sys.stderr
    t_start = time.perf_counter()
    campaign = load_campaign(path)
    out_dir = Path(out_dir) if out_dir else Path("results") / "campaigns" / campaign.name
    if workers is not None and workers < 1:
        raise InputError(f"--workers: expected a number >= 1, got {workers}")
    # the cluster starts while the points are validated, unless the journal already has them all
    journal = table.read_journal(out_dir)
    starting = None if all(p.run_id in journal for p in campaign.points()) else ClusterStart(workers, scheduler, dashboard)
    try:
        prepared = prepare(campaign, fmu_dir, builder)
        fingerprint = campaign.fingerprint(prepared.fingerprint_extra())
        _check_state(out_dir, fingerprint, campaign, len(prepared.points), resume)
    except BaseException:
        if starting is not None:
            starting.close()
        raise
    done = table.read_journal(out_dir)
    todo = [p for p in prepared.points if p.run_id not in done]
    progress = CampaignProgress(campaign.name, len(prepared.points), [r["status"] for r in done.values()],
                                stream=stream, enabled=show_progress)
    if done and show_progress:
        print(f"{campaign.name}: {len(done)} of {len(prepared.points)} runs already done in {out_dir}; running {len(todo)}",
              file=stream)
    start_up = 0.0
    if todo:
        starting = starting or ClusterStart(workers, scheduler, dashboard)  # the journal changed since it was first read
        start_up = _run_missing(starting, campaign, prepared, todo, done, out_dir, progress, f"{path}", t_start, stream)
    elif starting is not None:
        starting.close()
    progress.close()
    rows = [done[p.run_id] for p in prepared.points]
    tables = table.write_tables(out_dir, rows, campaign.swept)
    result = CampaignResult(campaign, out_dir, rows, len(todo), time.perf_counter() - t_start, start_up, tables)
    if make_plots and campaign.plots:
        from .plots import plot_campaign

        result.plots = plot_campaign(campaign, rows, out_dir)
    return result


def _run_missing(starting: ClusterStart, campaign: Campaign, prepared: Prepared, todo: list[Point],
                 done: dict[str, dict], out_dir: Path, progress: CampaignProgress, path: str, t_start: float, stream) -> float:
    """Submit the points in ``todo``, journal each row into ``done`` as it arrives; return the
    start-up time (until the first task could run). Whatever ends it, the tables keep what is done."""
    from distributed import as_completed

    try:
        client, _ = starting.get()
        if progress.enabled:
            link = starting.dashboard_link()
            print(f"{campaign.name}: {len(todo)} run{'s' if len(todo) != 1 else ''} on Dask; its dashboard (tasks, workers' CPU and memory): "
                  f"{link or 'none (--dashboard none, or the scheduler serves none)'}", file=stream, flush=True)
        blobs = client.scatter(prepared.blobs, hash=True)
        start_up = time.perf_counter() - t_start
        session = uuid.uuid4().hex[:8]
        keep = campaign.keep == "csv"
        futures = {}
        for p in todo:
            sh = prepared.shipments[p.scenario]
            needed = {h: blobs[h] for _, h in sh.files} | {h: blobs[h] for _, h, _ in sh.fmus}
            fut = client.submit(run_task, {"overrides": p.overrides}, sh, needed, campaign.timeout, keep,
                                key=f"uavcosim-{campaign.name}-{p.run_id}-{session}", pure=False)
            futures[fut] = p
        last_table = time.perf_counter()
        for fut in as_completed(list(futures)):
            p = futures.pop(fut)
            reply = _failure_reply(fut.exception()) if fut.status == "error" else fut.result()
            fut.release()
            if reply.get("files"):
                _keep_files(out_dir, p.run_id, reply.pop("files"))
            row = _row(p, prepared, reply)
            table.journal_row(out_dir, row)
            done[p.run_id] = row
            progress.update(row["status"])
            if time.perf_counter() - last_table > TABLE_EVERY_S:
                table.write_tables(out_dir, list(done.values()), campaign.swept)
                last_table = time.perf_counter()
        return start_up
    except BaseException as exc:
        progress.close()
        table.write_tables(out_dir, list(done.values()), campaign.swept)
        rest = (f"{len(done)} of {len(prepared.points)} runs done; "
                f"`uavcosim campaign {path} --out {out_dir} --resume` runs the rest")
        if isinstance(exc, (KeyboardInterrupt, UavcosimError)):
            print(f"{campaign.name}: stopped with {rest}", file=stream)
            raise
        # the cluster itself failed (a lost scheduler, a broken connection): say so, keep what is done
        raise RunError(f"the Dask cluster failed: {type(exc).__name__}: {exc}\n{rest}") from exc
    finally:
        starting.close()
