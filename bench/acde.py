"""The vectorised ACDE at B = 128 against the straightforward per-pair loop, and the error of
the state-subsampled estimate. Prints a table and writes ``bench/results/acde.json``.

    python bench/acde.py [--batch 128] [--loop-pairs 256]

The per-pair loop evaluates the model once per (j, k) pair on all states; it is timed on
``--loop-pairs`` pairs and scaled to all B^2 pairs (it would take minutes otherwise).
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import torch

from ria_core import Config
from ria_core.method.factory import build_model
from ria_core.method.intervention import acde, pairwise_l1


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=128)
    parser.add_argument("--loop-pairs", type=int, default=256)
    args = parser.parse_args()
    torch.manual_seed(0)
    B = args.batch
    model = build_model(Config.for_scale("paper"))
    obs, act, z = torch.randn(B, 3), torch.randn(B, 1), torch.randn(B, 10)

    with torch.no_grad():
        t0 = time.perf_counter()
        d_generic = acde(model.mean_fn, obs, act, z)
        t_generic = time.perf_counter() - t0
        t0 = time.perf_counter()
        d_fast_members = pairwise_l1(model.pairwise_mean(obs, act, z))  # [E, B, B]
        t_fast = time.perf_counter() - t0
        # The fast path measures each member's distance; compare member 0 with acde on member 0
        # (acde on model.mean_fn measures the distance of the ensemble-MEAN prediction instead).
        d_member0 = acde(lambda o, a, zz: model(o, a, zz)[0][0], obs, act, z)
        fast_err = float((d_fast_members[0] - d_member0).abs().max())
        # The straightforward version: one model call per pair, on all states.
        pairs = [(j, k) for j in range(B) for k in range(B)][: args.loop_pairs]
        d_loop = torch.zeros(B, B)
        t0 = time.perf_counter()
        for j, k in pairs:
            mu_j = model.mean_fn(obs, act, z[j].expand(B, -1))
            mu_k = model.mean_fn(obs, act, z[k].expand(B, -1))
            d_loop[j, k] = (mu_j - mu_k).abs().mean()
        t_loop = (time.perf_counter() - t0) * (B * B) / len(pairs)
        idx = tuple(zip(*pairs, strict=True))
        loop_err = float((d_loop[idx] - d_generic[idx]).abs().max())
        # The state-subsampled estimate: relative error against the full matrix.
        sub = {}
        for n in (8, 16, 32, 64):
            errs = []
            for s in range(10):
                g = torch.Generator().manual_seed(s)
                d_n = acde(model.mean_fn, obs, act, z, n_states=n, generator=g)
                errs.append(float((d_n - d_generic).norm() / d_generic.norm()))
            sub[n] = sum(errs) / len(errs)

    print(f"B = {B}")
    print(f"{'per-pair loop (all B^2 pairs, scaled)':42s} {t_loop:9.3f} s")
    print(f"{'acde (one call on B*B rows)':42s} {t_generic:9.3f} s  {t_loop / t_generic:7.1f}x")
    print(f"{'pairwise_mean + pairwise_l1 (late z)':42s} {t_fast:9.3f} s  {t_loop / t_fast:7.1f}x")
    print(
        f"max |loop - acde| on timed pairs: {loop_err:.2e}; "
        f"max |fast - acde| (member 0): {fast_err:.2e}"
    )
    for n, e in sub.items():
        print(f"n_states = {n:3d}: mean relative error {e:.3f}")
    out = Path(__file__).parent / "results" / "acde.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(
        json.dumps(
            {
                "batch": B,
                "seconds": {"loop_scaled": t_loop, "acde": t_generic, "fast": t_fast},
                "speedup": {"acde": t_loop / t_generic, "fast": t_loop / t_fast},
                "max_abs_diff_loop_vs_acde": loop_err,
                "max_abs_diff_fast_vs_acde_member0": fast_err,
                "subsample_relative_error": sub,
                "torch": torch.__version__,
                "threads": torch.get_num_threads(),
                "machine": platform.machine(),
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
