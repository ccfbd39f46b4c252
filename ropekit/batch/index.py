"""A batch's output tree: DIR/jobs/<id>/ (each job's run folder and its job.json) and the index,
DIR/index.json and DIR/index.csv, one row per job.

A job's folder appears whole or not at all: its files are written into DIR/jobs/.tmp-<id>-*,
then that folder is renamed to DIR/jobs/<id>. A batch killed at any moment leaves finished
job folders, perhaps a temporary folder (removed by the next run) and an index that is correct
for the jobs it lists as finished. job.json is what `--resume` trusts: a job is done when its
job.json says "completed" for the same scene (the same digest).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import shutil
import uuid
from pathlib import Path
from typing import Any, Iterable

from ..atomic import write_bytes_atomic
from ..run import dumps, write_json_atomic
from .job import COMPLETED, PENDING, Outcome
from .keys import locate, parse_key
from .spec import Batch, Job

JOBS_DIR = "jobs"
JOB_FILE = "job.json"
INDEX_JSON = "index.json"
INDEX_CSV = "index.csv"
_FIXED_COLUMNS = ("id", "status", "message", "wall_seconds", "folder")


def job_folder(root: Path, job: Job) -> Path:
    return root / JOBS_DIR / job.id


def pending_record(job: Job) -> dict[str, Any]:
    """The index row of a job that has not run (yet)."""
    return {"id": job.id, "status": PENDING, "message": "", "wall_seconds": None,
            "folder": f"{JOBS_DIR}/{job.id}", "digest": job.digest, "params": dict(job.params), "results": {}}


def key_results(summary: dict | None, record: Iterable[str] = ()) -> dict[str, Any]:
    """The index's result columns from a job's summary.json: how far it got (final time or load
    factor), its steps and Newton iterations, re-anchorings, every probe's final position, and
    the `record` key paths (missing ones are None)."""
    if summary is None:
        return {}
    steps = summary.get("steps")
    out: dict[str, Any] = {}
    if summary.get("analysis") == "dynamic":
        out["time"] = summary.get("time")
        out["frames"] = summary.get("frames")
        out["steps"] = steps.get("count") if isinstance(steps, dict) else None
        out["iterations"] = sum(i for i in steps.get("iterations", []) if i) if isinstance(steps, dict) else None
    else:
        out["load_factor"] = summary.get("load_factor")
        out["steps"] = len(steps) if isinstance(steps, list) else None
        out["iterations"] = sum(s.get("iterations") or 0 for s in steps) if isinstance(steps, list) else None
    out["reanchors"] = summary.get("reanchors")
    for i, probe in enumerate(summary.get("probes", [])):
        out[f"probes[{i}].position"] = probe.get("position")
    for text in record:
        try:
            out[text] = locate(summary, parse_key(text))
        except KeyError:
            out[text] = None
    return out


def store(root: Path, job: Job, outcome: Outcome, record: Iterable[str] = ()) -> dict[str, Any]:
    """Write a job's files and job.json into its folder (whole or not at all); its index row."""
    row = {**pending_record(job), "status": outcome.status, "message": outcome.message,
           "wall_seconds": outcome.wall_seconds, "results": key_results(outcome.summary, record)}
    jobs = root / JOBS_DIR
    jobs.mkdir(parents=True, exist_ok=True)
    tmp = jobs / f".tmp-{job.id}-{uuid.uuid4().hex[:12]}"
    try:
        tmp.mkdir()
        for name, data in outcome.files.items():
            path = tmp / name
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(data)
        (tmp / JOB_FILE).write_text(dumps(row) + "\n", encoding="utf-8")
        final = job_folder(root, job)
        if final.exists():
            shutil.rmtree(final)  # a failed or changed job's old folder; killed here, the job just reruns
        os.replace(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return row


def finished(root: Path, job: Job) -> dict[str, Any] | None:
    """The index row of a job that completed earlier with the same scene, from its job.json."""
    path = job_folder(root, job) / JOB_FILE
    try:
        row = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    if not isinstance(row, dict) or row.get("status") != COMPLETED or row.get("digest") != job.digest:
        return None
    return row


def remove_temporary(root: Path) -> None:
    """The temporary job folders that an interrupted batch left behind."""
    jobs = root / JOBS_DIR
    if jobs.is_dir():
        for path in jobs.glob(".tmp-*"):
            shutil.rmtree(path, ignore_errors=True)


def write_index(root: Path, batch: Batch, rows: list[dict[str, Any]]) -> None:
    """DIR/index.json (the batch and every row, nested) and DIR/index.csv (one flat line per job:
    the fixed columns, then params and results; vectors split into [0], [1], ... columns)."""
    counts = {status: sum(r["status"] == status for r in rows) for status in ("completed", "failed", "pending")}
    write_json_atomic(root / INDEX_JSON, {"batch": batch.name, "source": batch.source, "jobs": len(rows),
                                          **counts, "rows": rows})
    write_bytes_atomic(root / INDEX_CSV, index_csv(rows).encode("utf-8"))


def index_csv(rows: list[dict[str, Any]]) -> str:
    flat = [{**{k: r[k] for k in _FIXED_COLUMNS}, **_flatten(r["params"]), **_flatten(r["results"])} for r in rows]
    columns = list(_FIXED_COLUMNS)
    for row in flat:
        columns += [c for c in row if c not in columns]
    out = io.StringIO()
    writer = csv.DictWriter(out, columns, lineterminator="\n")
    writer.writeheader()
    for row in flat:
        writer.writerow({c: _cell(row.get(c)) for c in columns})
    return out.getvalue()


def _flatten(values: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for key, value in values.items():
        if isinstance(value, list) and all(isinstance(v, (int, float)) or v is None for v in value):
            out.update({f"{key}[{i}]": v for i, v in enumerate(value)})
        else:
            out[key] = value
    return out


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ""
    if isinstance(value, (int, str)):
        return str(value)
    return json.dumps(value, separators=(",", ":"))
