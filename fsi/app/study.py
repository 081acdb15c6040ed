"""Parameter studies: one base case, keys varied over lists, the cases run side by side.

``fsi study STUDY.toml -o DIR`` or :func:`run_study` (from a notebook). A study file::

    base = "case.toml"          # relative to the study file
    mode = "product"            # or "zip": lists of equal length, taken together
    [vary]
    "particles.0.aspect_ratio" = [2.0, 3.0]
    [set]                       # optional: overrides applied to every case
    "time.end" = 80.0

Every case (base + [set] + --set + the varied values) is built and validated before
anything runs or is written. Results (``DIR``):

- ``study.toml``: the study as run (resolved base path, mode, vary, set, overrides);
- ``cases/NAME/``: each case's ordinary results directory (see :mod:`fsi.io.output`), plus
  ``log.txt`` (the run's output), ``run.json`` (the run's end) and ``study-case.json``
  (a hash of the case as resolved and its summary row: what a rerun skips by);
- ``summary.csv``: one row per finished case, rewritten (atomically) as each finishes;
- ``figures/``: all cases' curves on one plot per quantity.

Each case runs in a fresh Python process (dolfinx, PETSc and gmsh are never forked),
locally (``jobs`` at a time) or on the workers of an existing Dask distributed cluster
(``scheduler``); then ``DIR`` must be on a file system that the workers see at the
same path. Rerunning the same study into ``DIR`` skips the cases already done there
(same resolved case) and runs the rest afresh.
"""

from __future__ import annotations

import copy
import csv
import hashlib
import itertools
import json
import math
import os
import re
import shutil
import subprocess
import sys
import time
import tomllib
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fsi.config.case import CaseError, apply_override, from_dict, parse_override, to_toml
from fsi.io.progress import CaseBar
from fsi.io.statistics import averages
from fsi.io.study_results import read_summary
from fsi.io.timeseries import half_turn_time, read_timeseries

MODES = ("product", "zip")
STUDY_KEYS = ("base", "mode", "vary", "set")
STATUSES = ("done", "failed", "stopped")
METRICS = ("status", "steps", "end_time", "wall_s", "half_turn_time",
           "mean_angular_velocity", "max_lateral_drift", "mean_coupling_iterations",
           "relative_viscosity", "relative_viscosity_error", "message")
MARKER = "study-case.json"
RUN_FILE = "run.json"
LOG_FILE = "log.txt"


class StudyError(CaseError):
    """A study file (or override, or results directory) that cannot be run."""


@dataclass(frozen=True)
class StudySpec:
    """A study: the base case file, how the varied lists combine, the fixed overrides.

    ``set_values`` is the study file's ``[set]`` table; ``overrides`` are ``--set``
    texts (``section.key=value``), applied after it."""

    base: Path
    mode: str = "product"
    vary: dict[str, list[Any]] = field(default_factory=dict)
    set_values: dict[str, Any] = field(default_factory=dict)
    overrides: tuple[str, ...] = ()
    source: str = "<study>"

    def record(self) -> dict[str, Any]:
        """The study as run (``DIR/study.toml``)."""
        return {"base": str(self.base), "mode": self.mode, "overrides": list(self.overrides),
                "vary": dict(self.vary), "set": dict(self.set_values)}


@dataclass(frozen=True)
class StudyCase:
    """One case of a study, validated: its name, varied values and resolved case."""

    name: str
    values: dict[str, Any]
    case_dict: dict[str, Any]
    digest: str  # sha256 of the resolved case (JSON, sorted keys)
    source: str

    def toml(self) -> str:
        return f"# {self.source}\n" + to_toml(self.case_dict)


@dataclass
class CaseRow:
    """One line of ``summary.csv`` (SI units; None: empty)."""

    case: str
    values: dict[str, Any]
    status: str
    steps: int | None = None
    end_time: float | None = None
    wall_s: float | None = None
    half_turn_time: float | None = None
    mean_angular_velocity: float | None = None
    max_lateral_drift: float | None = None
    mean_coupling_iterations: float | None = None
    relative_viscosity: float | None = None  # rheology.csv: past the transient
    relative_viscosity_error: float | None = None  # its standard error (batch means)
    message: str = ""

    def as_dict(self) -> dict[str, Any]:
        """Flat: ``case``, the varied keys, then the metrics."""
        d: dict[str, Any] = {"case": self.case, **self.values}
        d.update({k: getattr(self, k) for k in METRICS})
        return d


@dataclass(frozen=True)
class CaseJob:
    """What a worker needs to run one case (picklable, for Dask)."""

    name: str
    values: dict[str, Any]
    toml: str
    source: str
    digest: str
    outdir: str


# --------------------------------------------------------------------- study files
def _fail(src: str, key: str, value: Any, allowed: str) -> StudyError:
    return StudyError(f"{src}: {key} = {value!r}: {allowed}")


def load_study(path_or_spec: str | Path | dict[str, Any] | StudySpec,
               overrides: Sequence[str] = ()) -> StudySpec:
    """Read and check a study file (or an already parsed one: ``base`` then relative to
    the working directory); ``overrides`` are ``--set`` texts added to the study's."""
    if isinstance(path_or_spec, StudySpec):
        spec = path_or_spec
        return StudySpec(spec.base, spec.mode, spec.vary, spec.set_values,
                         (*spec.overrides, *overrides), spec.source)
    if isinstance(path_or_spec, dict):
        data, src, here = path_or_spec, "<study>", Path.cwd()
    else:
        p = Path(path_or_spec)
        src, here = str(p), p.parent
        if not p.is_file():
            raise StudyError(f"{src}: no such study file")
        try:
            data = tomllib.loads(p.read_text())
        except tomllib.TOMLDecodeError as err:
            raise StudyError(f"{src}: not valid TOML: {err}") from None
    for key in data:
        if key not in STUDY_KEYS:
            raise _fail(src, key, data[key], "unknown key; allowed: " + ", ".join(STUDY_KEYS))
    base = data.get("base")
    if not isinstance(base, str | Path) or not str(base):
        raise _fail(src, "base", base, "need the base case file (a path, relative to the "
                                       "study file)")
    base_path = (here / base).resolve()
    if not base_path.is_file():
        raise _fail(src, "base", str(base), f"no such case file ({base_path})")
    mode = data.get("mode", "product")
    if mode not in MODES:
        raise _fail(src, "mode", mode, "allowed: " + ", ".join(repr(m) for m in MODES))
    vary = data.get("vary")
    if not isinstance(vary, dict) or not vary:
        raise _fail(src, "vary", vary, "need a [vary] table: key = [values, ...]")
    for key, values in vary.items():
        _check_key(src, f"vary.{key!r}", key)
        if not isinstance(values, list) or not values:
            raise _fail(src, f"vary.{key!r}", values, "must be a non-empty list of values")
    if mode == "zip" and len({len(v) for v in vary.values()}) > 1:
        lengths = ", ".join(f"{k} has {len(v)}" for k, v in vary.items())
        raise StudyError(f"{src}: vary: {lengths} values: mode = 'zip' needs lists of "
                         "equal length (or mode = 'product')")
    fixed = data.get("set", {})
    if not isinstance(fixed, dict):
        raise _fail(src, "set", fixed, "must be a table: key = value")
    for key in fixed:
        _check_key(src, f"set.{key!r}", key)
        if key in vary:
            raise _fail(src, f"set.{key!r}", fixed[key], "is also varied ([vary])")
    for text in overrides:
        parse_override(text)  # CaseError for a malformed one
    return StudySpec(base_path, mode, {k: list(v) for k, v in vary.items()}, dict(fixed),
                     tuple(overrides), src)


def _check_key(src: str, label: str, key: str) -> None:
    if len([k for k in key.split(".") if k]) < 2:
        raise _fail(src, label, key, "expected section.key (particles.0.key for one particle)")


def combinations(spec: StudySpec) -> list[dict[str, Any]]:
    """The varied values of each case, in order (product: last key fastest)."""
    keys = list(spec.vary)
    lists = [spec.vary[k] for k in keys]
    combos = zip(*lists, strict=True) if spec.mode == "zip" else itertools.product(*lists)
    return [dict(zip(keys, c, strict=True)) for c in combos]


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, list):
        return "_".join(_fmt(x) for x in v)
    if isinstance(v, dict):
        return "_".join(f"{k}-{_fmt(x)}" for k, x in v.items())
    return str(v)


def _labels(keys: list[str]) -> dict[str, str]:
    """Each key's shortest unique tail: ``aspect_ratio``, or ``0.length`` and ``1.length``."""
    parts = {k: [c for c in k.split(".") if c] for k in keys}
    n = dict.fromkeys(keys, 1)
    while True:
        lab = {k: ".".join(parts[k][-n[k]:]) for k in keys}
        clash = [k for k in keys if list(lab.values()).count(lab[k]) > 1
                 and n[k] < len(parts[k])]
        if not clash:
            return lab
        for k in clash:
            n[k] += 1


def case_names(combos: list[dict[str, Any]]) -> list[str]:
    """Readable, file-system-safe, unique names: ``aspect_ratio=3,shape=rectangle``."""
    if not combos:
        return []
    lab = _labels(list(combos[0]))
    names: list[str] = []
    for c in combos:
        name = ",".join(f"{lab[k]}={_fmt(v)}" for k, v in c.items())
        name = re.sub(r"[^A-Za-z0-9._=,+-]", "_", name)
        if len(name) > 100:
            name = name[:90] + "-" + hashlib.sha1(name.encode()).hexdigest()[:8]
        base, i = name, 2
        while name in names:
            name, i = f"{base}-{i}", i + 1
        names.append(name)
    return names


def digest(case_dict: dict[str, Any]) -> str:
    """sha256 of a resolved case: what makes two runs the same run."""
    return hashlib.sha256(json.dumps(case_dict, sort_keys=True).encode()).hexdigest()


def expand(spec: StudySpec) -> list[StudyCase]:
    """Build and validate every case; StudyError naming each wrong case."""
    try:
        base = tomllib.loads(spec.base.read_text())
    except tomllib.TOMLDecodeError as err:
        raise StudyError(f"{spec.base}: not valid TOML: {err}") from None
    fixed = [(k.split("."), v) for k, v in spec.set_values.items()]
    fixed += [parse_override(t) for t in spec.overrides]
    combos = combinations(spec)
    names = case_names(combos)
    cases: list[StudyCase] = []
    errors: dict[str, list[str]] = {}  # message -> the cases that give it
    for name, values in zip(names, combos, strict=True):
        src = str(spec.base)
        data = copy.deepcopy(base)
        try:
            for keys, v in [*fixed, *((k.split("."), v) for k, v in values.items())]:
                apply_override(data, [k for k in keys if k], v, src)
            case = from_dict(data, src)
        except CaseError as err:
            errors.setdefault(str(err), []).append(name)
            continue
        d = case.to_dict()
        cases.append(StudyCase(name, values, d, digest(d), f"{spec.source}: case {name}"))
    if errors:
        lines = []
        for msg, bad in errors.items():
            which = (f"all {len(bad)} cases" if len(bad) == len(names) > 1 else
                     "case " + ", case ".join(bad[:5])
                     + (f" and {len(bad) - 5} more" if len(bad) > 5 else ""))
            lines.append(f"{spec.source}: {which}: {msg}")
        raise StudyError("\n".join(lines))
    return cases


# --------------------------------------------------------------------- one case
def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def metrics(results: Path) -> dict[str, Any]:
    """Particle 0's summary from a results directory: steps and end time (of its rows),
    half-turn time,
    mean angular velocity (net turn / time), max lateral drift |y - y0|, the mean
    strong-coupling iterations per step, and the relative viscosity past the transient
    with its standard error (rheology.csv; None where there is nothing to say)."""
    out: dict[str, Any] = dict.fromkeys(
        ("steps", "end_time", "half_turn_time", "mean_angular_velocity",
         "max_lateral_drift", "mean_coupling_iterations", "relative_viscosity",
         "relative_viscosity_error"))
    ts_file = results / "timeseries.csv"
    ts = read_timeseries(ts_file) if ts_file.is_file() else {}
    if ts and len(ts["time"]):
        m = ts["particle"] == 0
        t, th, y = ts["time"][m], ts["angle"][m], ts["y"][m]
        out["steps"] = len(t) - 1
        out["end_time"] = float(t[-1])
        out["half_turn_time"] = _finite(half_turn_time(t, th))
        if t[-1] > t[0]:
            out["mean_angular_velocity"] = float((th[-1] - th[0]) / (t[-1] - t[0]))
        out["max_lateral_drift"] = float(np.abs(y - y[0]).max())
    log = results / "coupling.csv"
    if log.is_file():
        its = np.loadtxt(log, delimiter=",", skiprows=1, ndmin=2)
        if its.size:
            out["mean_coupling_iterations"] = float(its[:, 1].mean())
    rheo = results / "rheology.csv"
    r = read_timeseries(rheo) if rheo.is_file() else {}
    if r and len(r["strain"]) > 1:
        avg = averages(r["strain"], r["relative_viscosity"])
        out["relative_viscosity"] = _finite(avg.mean)
        out["relative_viscosity_error"] = _finite(avg.error)
    return out


def _last_error(log: Path) -> str:
    """The last informative line of a run's log (a traceback's last line)."""
    try:
        lines = [ln.strip() for ln in log.read_text(errors="replace").splitlines() if ln.strip()]
    except OSError:
        return ""
    return lines[-1] if lines else ""


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def run_one(job: CaseJob) -> dict[str, Any]:
    """Run one case in a fresh Python process into ``job.outdir``; its summary row.

    Runs where it is called: in a thread of :func:`run_study`, or on a Dask worker."""
    out = Path(job.outdir)
    out.mkdir(parents=True, exist_ok=True)
    for f in (MARKER, RUN_FILE):
        (out / f).unlink(missing_ok=True)
    env = dict(os.environ, OMP_NUM_THREADS="1")
    # the child runs the same fsi as this process
    root = str(Path(__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join([root, *filter(None, [env.get("PYTHONPATH")])])
    cmd = [sys.executable, "-m", "fsi.app.study", "--run-case", str(out), job.source]
    start = time.perf_counter()
    with open(out / LOG_FILE, "w") as log:
        proc = subprocess.run(cmd, input=job.toml, stdout=log, stderr=subprocess.STDOUT,
                              env=env, text=True, check=False)
    wall = time.perf_counter() - start
    row = CaseRow(job.name, dict(job.values), "failed", wall_s=wall)
    for k, v in metrics(out).items():
        setattr(row, k, v)
    run_file = out / RUN_FILE
    if proc.returncode == 0 and run_file.is_file():
        end = json.loads(run_file.read_text())
        # the run's own count: a stop found before a step's row was written counts it
        row.steps, row.end_time = int(end["steps"]), float(end["time"])
        row.status = "stopped" if end["stopped"] else "done"
        row.message = end["stopped"] or ""
    elif proc.returncode < 0:
        row.message = f"killed by signal {-proc.returncode}; see {out / LOG_FILE}"
    else:
        row.message = (f"exit status {proc.returncode}: {_last_error(out / LOG_FILE)} "
                       f"(see {out / LOG_FILE})")
    _write_atomic(out / MARKER, json.dumps({"digest": job.digest, "row": asdict(row)},
                                           indent=1) + "\n")
    return asdict(row)


def _run_case_main(outdir: str, source: str) -> int:
    """Child process: the resolved case (TOML) on stdin, run into ``outdir``."""
    from mpi4py import MPI

    from fsi.app.runner import run_case

    case = from_dict(tomllib.loads(sys.stdin.read()), source)
    summary = run_case(case, outdir, MPI.COMM_WORLD, progress=False)
    end = {"steps": summary.steps, "time": summary.time, "wall": summary.wall,
           "stopped": summary.stopped}
    _write_atomic(Path(outdir) / RUN_FILE, json.dumps(end) + "\n")
    return 0


# --------------------------------------------------------------------- the study
def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str | Path):
        return json.dumps(str(v))  # a TOML basic string
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if math.isnan(v) else
                                                  ("inf" if v > 0 else "-inf"))
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    return str(v)


def study_toml(spec: StudySpec) -> str:
    rec = spec.record()
    lines = [f"# study as run (fsi study), from {spec.source}",
             f"base = {_toml_value(rec['base'])}", f"mode = {_toml_value(rec['mode'])}",
             f"overrides = {_toml_value(rec['overrides'])}", "", "[vary]"]
    lines += [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in rec["vary"].items()]
    lines += ["", "[set]"]
    lines += [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in rec["set"].items()]
    return "\n".join(lines) + "\n"


def _csv_value(v: Any) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return ""
    if isinstance(v, float):
        return f"{v:.10g}"
    if isinstance(v, str):
        return v
    return _toml_value(v)


def write_summary(path: Path, keys: list[str], rows: Iterable[dict[str, Any]]) -> None:
    """summary.csv, written to a temporary file and renamed over the old one."""
    columns = ["case", *keys, *METRICS]
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        for r in rows:
            w.writerow([_csv_value(r.get(c)) for c in columns])
    os.replace(tmp, path)


def _check_outdir(out: Path, spec: StudySpec, force: bool) -> None:
    """Refuse a directory holding something else (a run, another study) unless force;
    with force, clear what an earlier study wrote."""
    if not out.exists():
        return
    if not out.is_dir():
        raise StudyError(f"{out}: exists and is not a directory")
    record = out / "study.toml"
    if force:
        for sub in ("cases", "figures"):
            if (out / sub).is_dir():
                shutil.rmtree(out / sub)
        for f in ("summary.csv", "study.toml"):
            (out / f).unlink(missing_ok=True)
        return
    if record.is_file():
        try:
            old = tomllib.loads(record.read_text())
        except tomllib.TOMLDecodeError:
            old = {}
        new = tomllib.loads(study_toml(spec))
        if old != new:
            diff = [k for k in new if old.get(k) != new[k]] or ["study.toml"]
            raise StudyError(f"{out}: holds a different study (differs in: "
                             f"{', '.join(diff)}); use another directory, or --force to "
                             "replace it")
    elif any(out.iterdir()):
        raise StudyError(f"{out}: directory is not empty and holds no study "
                         "(use --force to write into it)")


def _done_row(case_dir: Path, case: StudyCase) -> dict[str, Any] | None:
    """The row of a case already done in ``case_dir`` as this very case, else None."""
    try:
        marker = json.loads((case_dir / MARKER).read_text())
    except (OSError, ValueError):
        return None
    row = marker.get("row", {})
    if marker.get("digest") != case.digest or row.get("status") != "done":
        return None
    return row


def _fmt_eta(s: float) -> str:
    return f"{s:.0f} s" if s < 120 else (f"{s / 60:.0f} min" if s < 7200 else
                                          f"{s / 3600:.1f} h")


def run_study(path_or_spec: str | Path | dict[str, Any] | StudySpec, outdir: str | Path,
              jobs: int | None = None, scheduler: Any = None, overrides: Sequence[str] = (),
              force: bool = False, progress: bool | Callable[[str], None] = True,
              ) -> list[dict[str, Any]]:
    """Run a study into ``outdir``; the summary rows (one dict per case, in study order).

    ``jobs``: cases at a time (default: the number of CPUs); ``scheduler``: the address of
    a Dask distributed scheduler (or a ``distributed.Client``) to run the cases on
    instead. Cases already done in ``outdir`` (same resolved case) are not rerun.
    Raises :class:`StudyError` (nothing written) for a study that cannot be run."""
    spec = load_study(path_or_spec, overrides)
    cases = expand(spec)
    if jobs is not None and jobs < 1:
        raise StudyError(f"--jobs {jobs}: must be >= 1")
    out = Path(outdir)
    _check_outdir(out, spec, force)
    say: Callable[[str], None]
    if callable(progress):
        say = progress
    else:
        def say(text: str) -> None:
            if progress:
                print(text, flush=True)

    (out / "cases").mkdir(parents=True, exist_ok=True)
    _write_atomic(out / "study.toml", study_toml(spec))
    keys = list(spec.vary)
    rows: dict[str, dict[str, Any]] = {}
    todo: list[CaseJob] = []
    for c in cases:
        d = out / "cases" / c.name
        row = _done_row(d, c)
        if row is not None:
            rows[c.name] = {"case": c.name, **c.values,
                            **{k: row.get(k) for k in METRICS}}
        else:
            todo.append(CaseJob(c.name, c.values, c.toml(), c.source, c.digest,
                                str(d.resolve())))
    order = [c.name for c in cases]

    def flush() -> None:
        write_summary(out / "summary.csv", keys, (rows[n] for n in order if n in rows))

    if rows:
        say(f"study: {len(rows)} of {len(cases)} cases already done in {out}")
        flush()
    bar = CaseBar(len(cases), len(rows), enabled=progress is True)
    client = None
    if scheduler is not None and todo:
        from distributed import Client

        client = Client(scheduler) if isinstance(scheduler, str) else scheduler
    try:
        cap = (jobs or os.cpu_count() or 1) if client is None else \
            max(1, sum(client.nthreads().values()))
        start = time.perf_counter()
        for finished, (job, row) in enumerate(_execute(todo, jobs, client), start=1):
            rows[job.name] = {"case": job.name, **job.values,
                              **{k: row.get(k) for k in METRICS}}
            flush()
            n_ok = sum(r["status"] == "done" for r in rows.values())
            left = len(todo) - finished
            eta = (time.perf_counter() - start) / finished * left
            msg = f": {row['message']}" if row["message"] else ""
            wall = f" in {row['wall_s']:.1f} s" if row.get("wall_s") is not None else ""
            say(f"study: {job.name} {row['status']}{wall}{msg}")
            bar.finished(f"{job.name} {row['status']}")
            say(f"study: {n_ok} done, {min(cap, left)} running, {len(rows) - n_ok} failed "
                f"or stopped, {max(0, left - cap)} waiting, of {len(cases)}"
                + (f"; ETA {_fmt_eta(eta)}" if left else ""))
    finally:
        bar.close()
        if client is not None and isinstance(scheduler, str):
            client.close()
    if any(r.get("status") for r in rows.values()):
        try:
            draw(out)
        except Exception as err:  # a figure must never lose the results
            print(f"fsi: study figures failed: {err}", file=sys.stderr)
    return [rows[n] for n in order]


def _execute(todo: list[CaseJob], jobs: int | None,
             client: Any) -> Iterator[tuple[CaseJob, dict[str, Any]]]:
    """Run the jobs (local processes, or on a Dask client's workers); yield (job, row)
    as each finishes."""
    if not todo:
        return
    if client is not None:
        from distributed import as_completed as dask_completed

        futures = {client.submit(run_one, job, pure=False,
                                 key=f"fsi-case-{job.name}-{job.digest[:12]}"): job
                   for job in todo}
        try:
            for fut in dask_completed(list(futures)):
                job = futures[fut]
                yield job, _row_or_failure(job, fut.exception, fut.result)
        finally:  # interrupted (Ctrl-C): the cases not started are not started
            client.cancel([f for f in futures if not f.done()])
        return
    from concurrent.futures import ThreadPoolExecutor, as_completed

    pool = ThreadPoolExecutor(max_workers=jobs or os.cpu_count() or 1)
    try:
        futures_ = {pool.submit(run_one, job): job for job in todo}
        for fut_ in as_completed(futures_):
            job = futures_[fut_]
            yield job, _row_or_failure(job, fut_.exception, fut_.result)
    finally:  # interrupted (Ctrl-C): wait for the running cases, start no more
        pool.shutdown(wait=True, cancel_futures=True)


def _row_or_failure(job: CaseJob, exception: Callable[[], BaseException | None],
                    result: Callable[[], dict[str, Any]]) -> dict[str, Any]:
    err = exception()
    if err is None:
        return result()
    row = CaseRow(job.name, dict(job.values), "failed",
                  message=f"{type(err).__name__}: {err}")
    return asdict(row)


# --------------------------------------------------------------------- figures
def draw(outdir: str | Path) -> list[Path]:
    """All cases' curves on one plot per quantity: ``DIR/figures/*.png``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    out = Path(outdir)
    series: list[tuple[str, dict[str, np.ndarray], bool]] = []
    for r in read_summary(out / "summary.csv"):
        d = out / "cases" / r["case"]
        f = d / "timeseries.csv"
        if not f.is_file():
            continue
        ts = read_timeseries(f)
        if not ts or not len(ts["time"]):
            continue
        m = ts["particle"] == 0
        svk = False
        if (d / "case.toml").is_file():
            parts = tomllib.loads((d / "case.toml").read_text()).get("particles", [{}])
            svk = parts[0].get("model") == "svk"
        label = r["case"].replace(",", ", ")
        series.append((label, {k: v[m] for k, v in ts.items()}, svk))
    figdir = out / "figures"
    figdir.mkdir(exist_ok=True)
    quantities = [("angle", "particle 0 angle [deg]", np.degrees),
                  ("angular_velocity", "particle 0 angular velocity [rad/s]", None),
                  ("y", "particle 0 lateral position y [mm]", lambda v: 1e3 * v)]
    if any(s[2] for s in series):
        quantities.append(("end_to_end_ratio", "particle 0 end-to-end / length", None))
    written: list[Path] = []
    for key, ylabel, scale in quantities:
        fig = Figure(figsize=(6.4, 4.0))
        FigureCanvasAgg(fig)
        ax = fig.add_subplot()
        for label, ts, svk in series:
            if key == "end_to_end_ratio" and not svk:
                continue
            v = ts[key] if scale is None else scale(ts[key])
            ax.plot(ts["time"], v, lw=1.5, label=label)
        ax.set_xlabel("time [s]")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        if series:
            ax.legend(fontsize="small")
        fig.tight_layout()
        path = figdir / f"{key}.png"
        fig.savefig(path, dpi=120)
        written.append(path)
    return written


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "--run-case":
        sys.exit(_run_case_main(sys.argv[2], sys.argv[3]))
    print("usage: python -m fsi.app.study --run-case OUTDIR SOURCE < case.toml "
          "(internal; use `fsi study`)", file=sys.stderr)
    sys.exit(2)
