"""Benchmark: training's speed with the pinned dispatch (wormopt/determinism.py) against the host's own.

Runs ``wormopt train OVERRIDES`` in fresh interpreters, alternating: "pinned" as every user runs it, "native"
with torch's kernels and MKL's branch chosen under the host's defaults before wormopt is imported (a torch
that computed first keeps its choice; the run says so in a RuntimeWarning, checked here). Each run's wall
time (``result.json``'s ``wall_s``: training only, no start-up) and the child's CPU time; medians and ratios.

``--variables``: which variable matters. A tiny run (tests/settings.py's TINY, budget=3, 256 timesteps) per
variable set to another value after wormopt pinned the rest (each library reads its variable at its first
call, so a child may still change one), for the dense and the segments policy; its policy weights against
the pinned run's, bitwise. GLIBC_TUNABLES hides AVX2 and FMA from the C library's maths functions (read at
start-up, so set in the child's environment), which the portable kernels call.

Usage: python bench/bench_dispatch.py [--rounds 5] [OVERRIDES...]   (default overrides: budget=5)
       python bench/bench_dispatch.py --variables
"""

from __future__ import annotations

import argparse
import hashlib
import io
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import torch

from wormopt.determinism import PINNED

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from settings import TINY  # noqa: E402

MAIN = "import runpy; runpy.run_module('wormopt.cli.main', run_name='__main__')"
# torch computes (a kernel and a matrix product) before wormopt pins anything: the host's own dispatch
NATIVE_FIRST = "import torch; torch.ones(4, 4).mm(torch.ones(4, 4)).tanh(); "
WARNING = "RuntimeWarning: torch ran with its"


def run(variant: str, overrides: list[str]) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in PINNED}  # the host's defaults
    first = NATIVE_FIRST if variant == "native" else ""
    with tempfile.TemporaryDirectory() as tmp:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        proc = subprocess.run(
            [sys.executable, "-c", first + MAIN, "train", *overrides, "hydra.run.dir=run"],
            cwd=tmp,
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        if proc.returncode != 0:
            raise SystemExit(proc.stderr)
        if (WARNING in proc.stderr) != (variant == "native"):
            raise SystemExit(f"{variant} run did not use the dispatch it measures:\n{proc.stderr}")
        record = json.loads((Path(tmp) / "run" / "result.json").read_text())
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"variant": variant, "wall_s": record["wall_s"], "cpu_s": cpu, "config": record["config"]}


# (label, variable set after wormopt's pin (None: removed), process environment)
VARIATIONS = [
    ("pinned", None, {}),
    ("ATEN_CPU_CAPABILITY=avx2", ("ATEN_CPU_CAPABILITY", "avx2"), {}),
    ("MKL_CBWR unset", ("MKL_CBWR", None), {}),
    ("MKL_CBWR=AUTO", ("MKL_CBWR", "AUTO"), {}),
    ("ONEDNN_MAX_CPU_ISA=SSE41", ("ONEDNN_MAX_CPU_ISA", "SSE41"), {}),
    ("GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX2,-FMA", None, {"GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX2,-FMA"}),
]


def weights_hash(variable: tuple[str, str | None] | None, env: dict, policy: str) -> str:
    """The policy weights' sha256 (16 digits) of a tiny run under ``variable`` and ``env``."""
    first = "import os, wormopt; "
    if variable is not None:
        name, value = variable
        first += f"os.environ.pop({name!r}); " if value is None else f"os.environ[{name!r}] = {value!r}; "
    overrides = [*TINY, "budget=3", "ppo.total_timesteps=256", f"ppo.policy={policy}", "hydra.run.dir=run"]
    with tempfile.TemporaryDirectory() as tmp:
        proc = subprocess.run(
            [sys.executable, "-c", first + MAIN, "train", *overrides],
            cwd=tmp,
            env={**os.environ, **env},
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        if proc.returncode != 0:
            raise SystemExit(proc.stderr)
        with zipfile.ZipFile(Path(tmp) / "run" / "model.zip") as z:
            state = torch.load(io.BytesIO(z.read("policy.pth")), map_location="cpu", weights_only=True)
    return hashlib.sha256(b"".join(t.numpy().tobytes() for t in state.values())).hexdigest()[:16]


def variables() -> None:
    pinned = {}
    print(f"{'variation':44s} {'mlp policy':28s} segments policy")
    for label, variable, env in VARIATIONS:
        cells = []
        for policy in ("mlp", "segments"):
            h = weights_hash(variable, env, policy)
            pinned.setdefault(policy, h)
            cells.append(f"{h} {'same' if h == pinned[policy] else 'DIFFERS'}")
        print(f"{label:44s} {cells[0]:28s} {cells[1]}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--variables", action="store_true", help="which variable changes a tiny run's weights")
    parser.add_argument("overrides", nargs="*", default=["budget=5"])
    args = parser.parse_args()
    if args.variables:
        variables()
        return
    rows = []
    for i in range(args.rounds):  # side by side, the order alternating so drifting load hits both alike
        for variant in ("pinned", "native") if i % 2 == 0 else ("native", "pinned"):
            rows.append(run(variant, args.overrides))
            r = rows[-1]
            print(f"round {i + 1} {variant:6s} wall {r['wall_s']:6.1f} s  cpu {r['cpu_s']:6.1f} s  {r['config']}")
    med = {
        (v, k): statistics.median(r[k] for r in rows if r["variant"] == v)
        for v in ("pinned", "native")
        for k in ("wall_s", "cpu_s")
    }
    for k in ("wall_s", "cpu_s"):
        print(
            f"median {k}: pinned {med['pinned', k]:.1f}, native {med['native', k]:.1f}, "
            f"pinned / native {med['pinned', k] / med['native', k]:.2f}"
        )
    print("learned:", {v: sorted({r["config"] for r in rows if r["variant"] == v}) for v in ("pinned", "native")})


if __name__ == "__main__":
    main()
