"""What a block reduction costs in a bandwidth-bound row kernel (diagnostic for the fluid step's
efficiency on GPUs, docs/benchmarks.md): y = x over an N x N float32 array in the "rows" layout of
kernels/linalg.py, plain and with the dot-product reduction the CG kernels carry, in its variants.

    python benchmarks/bench_reduction.py --device cuda --n 2048
"""

from __future__ import annotations

import argparse
import time

import warp as wp

wp.set_module_options({"enable_backward": False})


@wp.func
def copy_row(x: wp.array2d(dtype=wp.float32), nb: int, y: wp.array2d(dtype=wp.float32), tid: int):
    """y = x on the interleaved columns of thread tid; returns their sum of squares (float64)."""
    i = tid // nb
    s = wp.float64(0.0)
    if i < x.shape[0]:
        for j in range(tid - i * nb, x.shape[1], nb):
            v = x[i, j]
            y[i, j] = v
            s += wp.float64(v) * wp.float64(v)
    return s


@wp.kernel
def copy_rows(x: wp.array2d(dtype=wp.float32), nb: int, y: wp.array2d(dtype=wp.float32)):
    copy_row(x, nb, y, wp.tid())


@wp.kernel
def copy_rows_tile_sum(x: wp.array2d(dtype=wp.float32), nb: int, y: wp.array2d(dtype=wp.float32),
                       acc: wp.array(dtype=wp.float64)):
    """The CG kernels' reduction: a block sum, then one float64 atomic per block."""
    s = copy_row(x, nb, y, wp.tid())
    wp.tile_atomic_add(acc, wp.tile_sum(wp.tile(s)), offset=0)


@wp.kernel
def copy_rows_spread(x: wp.array2d(dtype=wp.float32), nb: int, y: wp.array2d(dtype=wp.float32),
                     acc: wp.array(dtype=wp.float64)):
    """Per-thread float64 atomics spread over acc's slots (no tile): the atomics' own cost."""
    tid = wp.tid()
    wp.atomic_add(acc, tid % acc.shape[0], copy_row(x, nb, y, tid))


def main():
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--device", default="cpu")
    p.add_argument("--n", type=int, default=2048)
    p.add_argument("--reps", type=int, default=50)
    a = p.parse_args()
    dev = wp.get_device(a.device)
    n = a.n
    x = wp.ones((n, n), dtype=wp.float32, device=dev)
    y = wp.zeros((n, n), dtype=wp.float32, device=dev)
    acc64 = wp.zeros(4096, dtype=wp.float64, device=dev)
    print(f"device {dev}, {n}x{n} float32, 2 arrays moved per launch ({2 * n * n * 4 / 1e6:.1f} MB)")
    print("| kernel | columns/thread | threads/block | us/launch | GB/s |")
    print("|---|---:|---:|---:|---:|")
    for chunk in (1, 4, 8, 16):
        for block in (256, 512):
            nb = max(1, -(-n // chunk))
            dim = -(-(n * nb) // block) * block
            for name, k, extra in (("copy", copy_rows, []), ("copy + tile_sum f64", copy_rows_tile_sum, [acc64]),
                                   ("copy + spread atomics f64", copy_rows_spread, [acc64])):
                args = [x, nb, y] + extra
                try:
                    wp.launch(k, dim=dim, inputs=args, device=dev, block_dim=block)
                    wp.synchronize_device(dev)
                    t0 = time.perf_counter()
                    for _ in range(a.reps):
                        wp.launch(k, dim=dim, inputs=args, device=dev, block_dim=block)
                    wp.synchronize_device(dev)
                except Exception as e:
                    print(f"| {name} | {chunk} | {block} | ERROR {type(e).__name__} | |")
                    continue
                us = (time.perf_counter() - t0) / a.reps * 1e6
                print(f"| {name} | {chunk} | {block} | {us:.1f} | {2 * n * n * 4 / us / 1e3:.0f} |", flush=True)


if __name__ == "__main__":
    main()
