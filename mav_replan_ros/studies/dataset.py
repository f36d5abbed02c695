"""``mav-replan dataset``: SJTR over sampled faults on Dask, written as resumable Parquet shards.

DIR/manifest.json fixes (n, seed, shard size, configuration); DIR/shard-NNNNN.parquet holds the
records of faults [NNNNN * size, (NNNNN + 1) * size). A shard is written to a temporary name and
renamed when complete, so an interrupted run loses at most the shards in flight, and a rerun with
the same arguments computes only the missing ones.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import time
from pathlib import Path

import numpy as np

from ..core.config.params import default_config_dir, load_config
from ..core.errors import InputError
from ..runtime.threads import SINGLE_THREAD_ENV
from .records import RECORDS_FORMAT
from .sampling import sample_faults
from .workers import solve_shard

MANIFEST = "manifest.json"

# Dask's own sampling inside each local worker, on by default: its statistical profiler walks the
# task thread's stack every 10 ms, taking the GIL from the replan it watches, and `evaluate`
# measures replan latency: off. So is the GIL monitor (every 1 ms; it runs only where the
# gilknocker package is installed, not in this project's environment). A cluster given by
# --scheduler keeps its own settings.
QUIET_WORKER = {"distributed.worker.profile.enabled": False, "distributed.admin.system-monitor.gil.enabled": False}
# The local workers' own log lines, CRITICAL only: an ERROR there is a task's exception, which the
# client raises itself, or a worker's heartbeat racing the cluster's close, which printed a
# traceback of distributed's internals after a finished 1 000-flight run.
WORKER_LOG_LEVEL = logging.CRITICAL


def config_hash(config_dir: Path) -> str:
    h = hashlib.sha256()
    for p in sorted(Path(config_dir).glob("*.yaml")):
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


# What a manifest written before a setting existed meant by its absence.
MANIFEST_DEFAULTS = {"state_dispersion": [0.0, 0.0, 0.0], "records": 1, "ceiling": False}


def ensure_manifest(out: Path, n: int, seed: int, shard_size: int, config_dir: Path, extra: dict | None = None) -> dict:
    """The manifest of the dataset in ``out``: written when there is none, else the one there,
    InputError when it was made with other settings (``MANIFEST_DEFAULTS`` for older files)."""
    want = {"n": n, "seed": seed, "shard_size": shard_size, "config_hash": config_hash(config_dir), "format": 1} | (
        extra or {}
    )
    path = out / MANIFEST
    if path.exists():
        have = MANIFEST_DEFAULTS | json.loads(path.read_text())
        diff = {k: (have.get(k), v) for k, v in want.items() if have.get(k) != v}
        if diff:
            raise InputError(
                f"{out} holds a dataset made with other settings "
                f"({', '.join(f'{k}: {a} != {b}' for k, (a, b) in diff.items())}); use another --out"
            )
        return have
    out.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(want, indent=1))
    tmp.replace(path)
    return want


def shard_path(out: Path, k: int) -> Path:
    return out / f"shard-{k:05d}.parquet"


def write_shard(path: Path, records: list[dict]) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    cols = {k: [r[k] for r in records] for k in records[0]}
    for k in [c for c in ("u1", "u3") if c in cols]:
        cols[k] = pa.array([np.asarray(v, np.float32) for v in cols[k]], type=pa.list_(pa.float32()))
    table = pa.table(cols)
    tmp = path.with_name(path.name + ".tmp")
    pq.write_table(table, tmp, compression="zstd")
    os.replace(tmp, path)


def read_dataset(directory: str | os.PathLike):
    """All complete shards of a dataset as one pyarrow Table."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    d = Path(directory)
    files = sorted(d.glob("shard-*.parquet"))
    if not files:
        raise InputError(f"no dataset shards in {d}")
    return pa.concat_tables([pq.read_table(f) for f in files])


def start_client(workers: int, scheduler: str | None):
    """A Dask client: an existing cluster, or a local one (one single-threaded process per worker)."""
    os.environ.update(SINGLE_THREAD_ENV)  # inherited by spawned worker processes
    import dask
    from dask.distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler), None
    dask.config.set({"distributed.nanny.pre-spawn-environ": dict(SINGLE_THREAD_ENV)} | QUIET_WORKER)
    cluster = LocalCluster(
        n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0", silence_logs=WORKER_LOG_LEVEL
    )
    return Client(cluster), cluster


def generate(
    n: int,
    seed: int,
    out,
    workers: int = 2,
    scheduler: str | None = None,
    shard_size: int = 50,
    config_dir=None,
    progress: bool = True,
    state_dispersion=(0.0, 0.0, 0.0),
) -> dict:
    """Generate (or complete) a dataset of cold-start SJTR solves, each fault state perturbed by
    ``state_dispersion`` (1-sigma m, m/s, kg); returns throughput figures."""
    sd = [float(x) for x in state_dispersion]
    return run_sharded(
        solve_shard,
        {"state_dispersion": sd},
        n,
        seed,
        out,
        workers,
        scheduler,
        shard_size,
        config_dir,
        progress,
        "dataset",
        manifest_extra={"state_dispersion": sd, "records": RECORDS_FORMAT},
    )


def run_sharded(
    task,
    task_kwargs: dict,
    n: int,
    seed: int,
    out,
    workers: int,
    scheduler,
    shard_size: int,
    config_dir,
    progress: bool,
    desc: str,
    manifest_extra: dict | None = None,
    inputs: list | None = None,
    unit: str = "fault",
) -> dict:
    """Run ``task(config_dir, indices, inputs[indices], **task_kwargs) -> records``, one Dask task per
    shard, writing each finished shard at once (resumable). ``inputs`` holds one item per index
    (default: the sampled faults (t_fail, eta))."""
    from dask.distributed import as_completed
    from tqdm import tqdm

    if n < 1 or shard_size < 1 or workers < 1:
        raise InputError("--n, --shard-size and --workers must be at least 1")
    config_dir = Path(config_dir) if config_dir else default_config_dir()
    cfg = load_config(config_dir)
    out = Path(out)
    ensure_manifest(out, n, seed, shard_size, config_dir, manifest_extra)
    items = sample_faults(cfg, n, seed).tolist() if inputs is None else list(inputs)
    n_shards = (n + shard_size - 1) // shard_size
    todo = [k for k in range(n_shards) if not shard_path(out, k).exists()]
    stats = {
        "shards": n_shards,
        "already_done": n_shards - len(todo),
        "solved": 0,
        "wall_s": 0.0,
        "workers": workers,
        "solves_per_s": 0.0,
        "solves_per_s_per_worker": 0.0,
    }
    if not todo:
        return stats
    client, cluster = start_client(workers, scheduler)
    t0 = time.perf_counter()
    try:
        futs = {}
        for k in todo:
            idx = list(range(k * shard_size, min(n, (k + 1) * shard_size)))
            f = client.submit(
                task,
                str(config_dir),
                idx,
                [items[i] for i in idx],
                key=f"{desc}-{seed}-{k}-{os.getpid()}",
                pure=False,
                **task_kwargs,
            )
            futs[f] = (k, len(idx))
        bar = tqdm(total=sum(v[1] for v in futs.values()), unit=unit, disable=not progress, smoothing=0.1, desc=desc)
        for fut in as_completed(list(futs)):
            k, m = futs[fut]
            write_shard(shard_path(out, k), fut.result())
            stats["solved"] += m
            bar.update(m)
        bar.close()
    finally:
        stats["wall_s"] = time.perf_counter() - t0
        client.close()
        if cluster is not None:
            cluster.close()
    stats["solves_per_s"] = stats["solved"] / stats["wall_s"] if stats["wall_s"] > 0 else 0.0
    stats["solves_per_s_per_worker"] = stats["solves_per_s"] / workers
    return stats
