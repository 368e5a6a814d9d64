#!/usr/bin/env python3
"""Fleet scan on Ray: fan `mlcp-audit scan --shard I/N` out as Ray tasks, retry failed shards,
then run `mlcp-audit report` over the partitioned output.

The work itself is done by the `mlcp-audit` binary; this driver only schedules it. Every shard
is a deterministic share of the inputs (a stable hash of each location, see `scan --shard`), and
`scan` resumes from the shard's manifest, so a retried or re-run shard skips the logs it already
finished and the result does not depend on which worker ran what.

    python deploy/ray/driver.py --address auto \
        --binary /opt/mlcp-audit/bin/mlcp-audit \
        --inputs s3://fleet-logs/2026-12-17/ --out s3://fleet-scans/2026-12-17/ \
        --logs-per-shard 200 --retries 3 -- --ttc 2.5

Arguments after `--` are passed to every `scan` unchanged (`--model FILE`, `--ttc S`,
`--scan-config FILE`, ...). The binary and any file named there must exist at the same path on
every node (or be an object-store location). Exit status: 0 when every shard and the report
succeeded, 1 when a shard failed after its retries or the report failed (the shards that
finished are kept; a rerun with the same arguments resumes), 2 on bad arguments or a failed
listing (a prefix that cannot be listed; an unreadable local file is not one: it becomes an
`error` row of its shard).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from dataclasses import dataclass

import ray


class ShardFailed(RuntimeError):
    """A shard's `scan` exited with a status that means it did not finish."""


@dataclass
class ShardResult:
    shard: int
    shards: int
    seconds: float
    exit_code: int
    node: str
    tail: str


# Exit codes of `mlcp-audit scan` that mean the shard finished: 0 nothing found, 3 events
# found, 4 some logs unreadable (each is an `error` row in the manifest; rerunning cannot help).
SCAN_DONE = (0, 3, 4)


def scan_command(binary: str, inputs: list[str], out: str, shard: int, shards: int, jobs: int,
                 scan_args: list[str]) -> list[str]:
    """`binary scan INPUTS --shard shard/shards --out OUT --jobs JOBS SCAN_ARGS` (no `--jobs`
    of ours when SCAN_ARGS has one)."""
    threads = [] if any(a == "--jobs" or a.startswith("--jobs=") for a in scan_args) \
        else ["--jobs", str(jobs)]
    return [binary, "scan", *inputs, "--shard", f"{shard}/{shards}", "--out", out, *threads,
            *scan_args]


def scan_env(jobs: int) -> dict[str, str]:
    """The scan's environment: the worker's, with the scan's thread count for every thread pool
    it starts, and the worker's pid, so the scan dies with the worker (`mlcp-audit` sets
    PR_SET_PDEATHSIG itself; no `preexec_fn`, which is unsafe in Ray's threaded workers)."""
    env = dict(os.environ)
    env["RAYON_NUM_THREADS"] = str(jobs)
    env["MLCP_AUDIT_DIE_WITH_PARENT"] = str(os.getpid())
    return env


@ray.remote
def scan_shard(binary: str, inputs: list[str], out: str, shard: int, shards: int, jobs: int,
               scan_args: list[str]) -> ShardResult:
    """One Ray task: the shard's `scan` on `jobs` threads (the task's CPUs)."""
    cmd = scan_command(binary, inputs, out, shard, shards, jobs, scan_args)
    started = time.monotonic()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=scan_env(jobs))
    tail = (proc.stdout[-2000:] + proc.stderr[-2000:]).strip()
    if proc.returncode not in SCAN_DONE:
        raise ShardFailed(f"shard {shard}/{shards}: scan exited {proc.returncode}: {tail}")
    return ShardResult(shard, shards, time.monotonic() - started, proc.returncode,
                       ray.util.get_node_ip_address(), tail)


def list_inputs(binary: str, inputs: list[str]) -> list[str]:
    """The log locations under `inputs`, as `scan` itself would find them (`mlcp-audit ls`)."""
    proc = subprocess.run([binary, "ls", *inputs, "--json"], capture_output=True, text=True)
    # 4: some local path could not be read; it is listed as an error row, and `scan` reports it
    # as an `error` row of its shard, so the run goes on.
    if proc.returncode not in (0, 4):
        print(f"error: listing {' '.join(inputs)} failed: {proc.stderr.strip()}", file=sys.stderr)
        sys.exit(2)
    return [json.loads(line)["location"] for line in proc.stdout.splitlines() if line.strip()]


def shard_count(n_logs: int, logs_per_shard: int, shards: int | None) -> int:
    if shards is not None:
        return max(1, shards)
    return max(1, math.ceil(n_logs / max(1, logs_per_shard)))


def run_shards(args: argparse.Namespace, shards: int) -> list[ShardResult]:
    """Submit every shard and wait; print one progress line per finished shard."""
    task = scan_shard.options(max_retries=args.retries, retry_exceptions=True,
                              num_cpus=args.cpus_per_shard)
    jobs = max(1, int(args.cpus_per_shard))
    pending = {
        task.remote(args.binary, args.inputs, args.out, i, shards, jobs, args.scan_args): i
        for i in range(shards)
    }
    done: list[ShardResult] = []
    failed: list[str] = []
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1)
        shard = pending.pop(ready[0])
        try:
            result = ray.get(ready[0])
            done.append(result)
            print(f"[{len(done) + len(failed)}/{shards}] shard {shard} done in "
                  f"{result.seconds:.1f} s on {result.node} (exit {result.exit_code})", flush=True)
        except (ray.exceptions.RayError, ShardFailed) as err:
            failed.append(f"shard {shard}: {err}")
            print(f"[{len(done) + len(failed)}/{shards}] shard {shard} FAILED after "
                  f"{args.retries} retries: {err}", file=sys.stderr, flush=True)
    if failed:
        raise ShardFailed(f"{len(failed)} of {shards} shards failed; rerun to resume:\n"
                          + "\n".join(failed))
    return done


def run_report(args: argparse.Namespace) -> None:
    if args.no_report:
        return
    report_out = args.report_out or args.out.rstrip("/") + "/report"
    cmd = [args.binary, "report", args.out, "--out", report_out]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise ShardFailed(f"report failed ({proc.returncode}): {proc.stderr.strip()}")
    print(f"report: {report_out}", flush=True)


def parse_args(argv: list[str]) -> argparse.Namespace:
    scan_args: list[str] = []
    if "--" in argv:
        cut = argv.index("--")
        argv, scan_args = argv[:cut], argv[cut + 1:]
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--address", default=os.environ.get("RAY_ADDRESS", "auto"),
                   help="Ray cluster address (default: $RAY_ADDRESS or auto)")
    p.add_argument("--binary", default="mlcp-audit", help="mlcp-audit on every node")
    p.add_argument("--inputs", nargs="+", required=True, help="log locations or prefixes")
    p.add_argument("--out", required=True, help="output location (local path or prefix)")
    p.add_argument("--shards", type=int, help="number of shards (default: from --logs-per-shard)")
    p.add_argument("--logs-per-shard", type=int, default=200)
    p.add_argument("--retries", type=int, default=3, help="retries per failed shard")
    p.add_argument("--cpus-per-shard", type=float, default=1.0,
                   help="CPUs Ray reserves per shard; the scan runs on that many threads "
                        "(`--jobs`, at least 1)")
    p.add_argument("--report-out", help="where report writes (default: OUT/report)")
    p.add_argument("--no-report", action="store_true")
    args = p.parse_args(argv)
    args.scan_args = scan_args
    if args.retries < 0 or (args.shards is not None and args.shards < 1):
        p.error("--retries must be >= 0 and --shards >= 1")
    return args


def main(argv: list[str]) -> int:
    args = parse_args(argv)
    locations = list_inputs(args.binary, args.inputs)
    shards = shard_count(len(locations), args.logs_per_shard, args.shards)
    print(f"{len(locations)} logs under {' '.join(args.inputs)} -> {shards} shards", flush=True)
    ray.init(address=args.address, log_to_driver=False)
    started = time.monotonic()
    try:
        results = run_shards(args, shards)
        run_report(args)
    except ShardFailed as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    finally:
        ray.shutdown()
    busy = sum(r.seconds for r in results)
    print(f"all {shards} shards done in {time.monotonic() - started:.1f} s "
          f"({busy:.1f} s of shard time)", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
