"""Fast sine and cosine transforms for the uniform axes of a grid (kernels/trig_transform.py).

On a uniform axis the 1D operators of rcfdem_warp/stencil.py (cell or face unknowns, Neumann or Dirichlet
ends) have trigonometric eigenvectors ``v_k(j) = f(theta (k + a)(j + b))``, f = cos or sin,
``theta = pi / L`` with L = n, n + 1 or n + 1/2 (the DCT and DST families). ``trig_family`` finds the family
of an axis by checking every candidate against the operator itself (no table of boundary kinds to keep in
step with stencil.py), and ``AxisTransform`` applies the W-orthonormal basis ``S`` (``S^T W S = I``) or its
transpose along one axis of a 2D array with a length-``2L`` complex FFT: ``O(n log n)`` per line where the
dense basis of rcfdem_warp/fast_diagonalization.py costs ``O(n^2)``.

Axes that are periodic, stretched, or have the quadratic wall closure (whose extents are not uniform) have no
family: the solver then transforms the other axis, or uses the dense form.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import warp as wp

from rcfdem_warp.kernels import trig_transform as KT

from .stencil import AxisStencil

__all__ = ["AxisTransform", "TrigFamily", "family_basis", "fft_cells", "radix_plan", "transformed_axis", "trig_family"]

POW2_RADICES = (8, 4, 2)
ODD_RADICES = (3, 5, 7)
"""The FFT's radices (kernels/trig_transform.py fft_stage: a butterfly each); an axis whose transform length has
another prime factor has no fast form."""


def radix_plan(p: int) -> list[int] | None:
    """P's factors in POW2_RADICES and ODD_RADICES, as few as possible, or None when P has another prime
    factor. Every stage fuses where it stands (kernels/trig_transform.py), so the order only sets the round-off;
    it stays the one the validations ran with: powers of two at both ends where P has two."""
    e = 0
    while p % 2 == 0 and p > 1:
        p //= 2
        e += 1
    odd = []
    for r in ODD_RADICES:
        while p % r == 0:
            odd.append(r)
            p //= r
    if p != 1:
        return None
    pow2 = [8] * (e // 3) + {0: [], 1: [2], 2: [4]}[e % 3]
    return [pow2[0], *odd, *pow2[1:]] if len(pow2) >= 2 else pow2 + odd


def fft_cells(n: int) -> int:
    """The smallest cell count >= n with no prime factor above 7: an axis of that many cells then has the FFT
    form for its cell and its face unknowns (transforms of length 2n in the radices)."""
    m = max(int(n), 1)
    while radix_plan(2 * m) is None:
        m += 1
    return m


@dataclass(frozen=True)
class TrigFamily:
    """Eigenvectors ``v_k(j) = f(pi (k + a)(j + b) / length)``, f = sin if ``sine`` else cos."""

    length: float
    a: float
    b: float
    sine: bool

    @property
    def fft_length(self) -> int:
        return int(round(2 * self.length))

    def vectors(self, n: int, modes=None) -> np.ndarray:
        """v[j, k] for j < n and the modes k (all n by default)."""
        k = np.arange(n) if modes is None else np.asarray(modes)
        arg = np.pi * np.outer(np.arange(n) + self.b, k + self.a) / self.length
        return np.sin(arg) if self.sine else np.cos(arg)


def _is_uniform_open(st: AxisStencil) -> bool:
    return st.n >= 2 and not st.periodic and st.uniform


def _apply(st: AxisStencil, v: np.ndarray) -> np.ndarray:
    """A v for the columns of v (the tridiagonal stencil: O(n) per column, where st.matrix() @ v is O(n^2))."""
    return st.dg[:, None] * v - st.cm[:, None] * v[st.im] - st.cp[:, None] * v[st.ip]


def _eigen_fit(st: AxisStencil, h: float, v: np.ndarray) -> np.ndarray | None:
    """Rayleigh quotients of the columns of v as eigenvalues of ``A v = lam h v``, or None where a column is
    not an eigenvector to round-off (or is zero)."""
    nv = np.linalg.norm(v, axis=0)
    if np.any(nv < 1e-6 * np.sqrt(v.shape[0])):
        return None
    av = _apply(st, v)
    lam = np.einsum("jk,jk->k", v, av) / (h * nv**2)
    res = np.linalg.norm(av - h * lam * v, axis=0)
    scale = (np.abs(st.dg) + np.abs(st.cm) + np.abs(st.cp)).max() * nv  # >= the max row sum of |A|
    return lam if np.all(res <= 1e-9 * scale) else None


def trig_family(st: AxisStencil) -> TrigFamily | None:
    """The family of the axis's eigenvectors, or None (not uniform, periodic, no matching family, or a
    transform length with a prime factor above 7)."""
    if not _is_uniform_open(st):
        return None
    n, h = st.n, float(st.w[0])
    probe = sorted({0, 1, n // 2, n - 1})
    for length in (n, n + 1, n + 0.5):
        if radix_plan(int(round(2 * length))) is None:
            continue
        for ka in (0.0, 0.5, 1.0):
            for jb in (0.0, 0.5, 1.0):
                for sine in (False, True):
                    fam = TrigFamily(float(length), ka, jb, sine)
                    if _eigen_fit(st, h, fam.vectors(n, probe)) is None:
                        continue
                    lam = _eigen_fit(st, h, fam.vectors(n))
                    # distinct eigenvalues: the n vectors are independent (and W-orthogonal, A being symmetric)
                    if lam is not None and np.all(np.diff(np.sort(lam)) > 1e-9 * max(1.0, abs(lam).max())):
                        return fam
    return None


def transformed_axis(sx: AxisStencil, sy: AxisStencil) -> tuple[int, TrigFamily] | None:
    """(axis, family) for the operator of axes (sx, sy): the axis to transform by FFT (y preferred: the lines
    along x then have neighbouring threads on neighbouring entries) and its trig family; None when neither axis
    has a family or the other axis is periodic (its lines would be cyclic)."""
    for axis, st, other in ((1, sy, sx), (0, sx, sy)):
        fam = trig_family(st)
        if fam is not None and not other.periodic:
            return axis, fam
    return None


def family_basis(st: AxisStencil, fam: TrigFamily) -> tuple[np.ndarray, np.ndarray]:
    """(lam, d): the eigenvalues of ``A s = lam W s`` and the factors that make ``S[:, k] = d_k v_k``
    W-orthonormal."""
    h = float(st.w[0])
    v = fam.vectors(st.n)
    lam = _eigen_fit(st, h, v)
    return lam, 1.0 / np.sqrt(h * (v**2).sum(axis=0))


def _phases(theta: float, scale: np.ndarray, offset: float, shift: float, n: int) -> np.ndarray:
    """scale_l exp(i theta offset (l + shift)) for l < n, as n x 2 float64."""
    ang = theta * offset * (np.arange(n) + shift)
    return np.stack([scale * np.cos(ang), scale * np.sin(ang)], axis=1)


class AxisTransform:
    """``S^T`` (``forward``) or ``S`` (``back``) of a trig family along ``axis`` of n x m (axis 0) or m x n
    (axis 1) arrays, with its FFT's twiddles and two complex work arrays of ceil(m / 2) lines (two real lines
    per complex FFT, kernels/trig_transform.py)."""

    def __init__(self, fam: TrigFamily, d: np.ndarray, axis: int, other: int, device):
        n = len(d)
        self.axis, self.device, self.n = axis, device, n
        p = fam.fft_length
        self.stages = []
        ns = 1
        for r in radix_plan(p):
            self.stages.append((r, ns))
            ns *= r
        theta = 2.0 * np.pi / p
        t = theta * np.arange(p)
        v2 = wp.vec2d
        self.tw = wp.array(np.stack([np.cos(t), np.sin(t)], axis=1), dtype=v2, device=device)
        ones = np.ones(n)
        # forward: out_k = d_k sum_l f(theta (k + a)(l + b)) in_l; back: out_j = sum_k f(theta (j + b)(k + a)) d_k in_k.
        # pre_l = s_l exp(i theta alpha (l + beta)) (alpha, beta = a, b forward; b, a back), post as below
        self.fwd_pre = wp.array(_phases(theta, ones, fam.a, fam.b, n), dtype=v2, device=device)
        self.fwd_post = self._pair_post(theta, _phases(theta, d, fam.b, 0.0, n), fam.a, fam.a * fam.b, p, device)
        self.fwd_two_alpha = int(round(2 * fam.a))
        self.back_pre = wp.array(_phases(theta, d, fam.b, fam.a, n), dtype=v2, device=device)
        self.back_post = self._pair_post(theta, _phases(theta, ones, fam.a, 0.0, n), fam.b, fam.a * fam.b, p, device)
        self.back_two_alpha = int(round(2 * fam.b))
        self.part = 1 if fam.sine else 0
        lines = (other + 1) // 2
        shape = (p, lines) if axis == 0 else (lines, p)
        self.bufs = (wp.zeros(shape, dtype=v2, device=device), wp.zeros(shape, dtype=v2, device=device))
        self.out_dim = (n, lines) if axis == 0 else (lines, n)

    @staticmethod
    def _pair_post(theta, post: np.ndarray, alpha: float, alpha_beta: float, p: int, device):
        """(mirror, pa, pb) of kernels/trig_transform.py trig_post: k' = -k - 2 alpha mod P, pa = post / 2,
        pb = post exp(2 i theta alpha beta) / 2."""
        n = len(post)
        mirror = (-np.arange(n) - int(round(2 * alpha))) % p
        z = (post[:, 0] + 1j * post[:, 1]) / 2
        zb = z * np.exp(2j * theta * alpha_beta)
        as2 = lambda c: wp.array(np.stack([c.real, c.imag], axis=1), dtype=wp.vec2d, device=device)  # noqa: E731
        return wp.array(mirror.astype(np.int32), dtype=wp.int32, device=device), as2(z), as2(zb)

    @property
    def _fused_last(self) -> bool:
        return len(self.stages) >= 2  # one stage is the first: trig_post then separates its output

    def forward(self, x: wp.array, out: wp.array) -> None:
        """out = S^T x along the axis (x in any float precision, out float64)."""
        self._apply(KT.fft_first, x, (KT.fft_last64, KT.trig_post64), out, self.fwd_pre,
                    self.fwd_post, self.fwd_two_alpha)

    def back(self, c: wp.array, out: wp.array) -> None:
        """out = S c along the axis (c float64, out in any float precision)."""
        self._apply(KT.fft_first64, c, (KT.fft_last, KT.trig_post), out, self.back_pre,
                    self.back_post, self.back_two_alpha)

    def _apply(self, first, x, last, out, pre, post, two_alpha) -> None:
        """The stages, the first fused with ``pre`` (kernel ``first``) and the last with ``post`` (``last[0]``;
        ``last[1]``, a pass of its own, after a one-stage transform). Forward and back use different kernels
        for their real ends: a CPU graph (Warp 1.20.1) replayed a generic kernel wrong when two of its overloads
        were launched in one capture."""
        dev, axis = self.device, self.axis
        cur, other = self.bufs  # cur holds the latest values
        p = self.tw.shape[0]

        def dim(r):
            return (p // r, cur.shape[1]) if axis == 0 else (cur.shape[0], p // r)

        stages = list(self.stages)
        r, _ = stages.pop(0)
        wp.launch(first, dim=dim(r), inputs=[x, axis, pre, r, p // r, cur], device=dev)
        last_stage = stages.pop() if self._fused_last else None
        for r, ns in stages:
            wp.launch(KT.fft_stage, dim=dim(r), inputs=[cur, other, axis, r, ns, p // r, p // (r * ns), self.tw],
                      device=dev)
            cur, other = other, cur
        mirror, pa, pb = post
        if last_stage is not None:
            r, ns = last_stage
            wp.launch(last[0], dim=dim(r), inputs=[cur, axis, r, ns, two_alpha, self.tw, pa, pb, self.part, out],
                      device=dev)
        else:
            wp.launch(last[1], dim=self.out_dim, inputs=[cur, axis, mirror, pa, pb, self.part, out], device=dev)
