"""Dense ReLU networks whose training arithmetic is the same on every x86-64 CPU and thread count.

The A2C agent (:mod:`freemesh.learn.a2c`) and the FNN (:mod:`freemesh.learn.fnn`) train through
this module rather than torch, because torch's CPU results depend on the machine (measured with
torch 2.13 by re-running every recorded aten op under another ``ATEN_CPU_CAPABILITY``, MKL
branch or thread count): ``nn.Linear``'s initialisation (``uniform_``), ``softmax``,
``log_softmax`` and its backward, the fused and the foreach Adam (``_fused_adam_``, ``lerp_``,
``addcmul_``) and SGD's ``add_(alpha=)`` round differently with the ``default`` and the
``avx2`` kernels (fused multiply-adds, Sleef's ``exp``); ``linear``/``addmm``/``mm`` go to MKL,
whose kernel follows the CPU (``MKL_CBWR`` changes them) and, for the weight gradient summed
over a batch, the thread count. A different float early in A2C means other sampled actions,
other episodes, another policy.

Here every sum has one order, written out: over a layer's inputs for its outputs, over its
outputs for the input gradient, over the samples for the weight gradient, in index order, in
compiled loops without ``fastmath``. LLVM vectorises such loops across the independent outputs
only: it neither reorders a sum nor fuses a multiply and an add without ``fastmath``, so the
vector width (AVX2, AVX-512) changes the speed and not a bit. Threads split the independent
outputs, never a sum, so their number changes the speed only as well. The optimisers are
elementwise numpy (one IEEE operation at a time, exact whatever the SIMD width), the
initialisation is numpy's generator. ``exp`` and ``log`` are this module's own, in IEEE
operations (:func:`exp`, :func:`log`): libm's differ by CPU (glibc's variant for a CPU without
FMA rounds about one argument of ``exp`` in 1,500 otherwise).

A network is a list of layers ``(w, b)``, ``w`` of shape ``(inputs, outputs)`` so that a
layer is ``h @ w + b`` (the policy file's layout), ReLU between layers, the last linear.
"""

from __future__ import annotations

import contextlib
import itertools
import math
from collections.abc import Iterator

import numba as nb
import numpy as np
from numba.core.registry import CPUDispatcher

Layers = list[tuple[np.ndarray, np.ndarray]]


# ------------------------------------------------------------------------------ kernels


def _kernel(**options):
    """``numba.njit`` (with ``options``) and numba's own on-disk cache, stamped by this file.

    The kernels below call no compiled function of another file (this module imports nothing
    of the package), so numba's per-file stamp is right for them, and they stay out of the
    meshing kernels' stamp (:data:`freemesh.geom.compiled.KERNEL_FILES`): an edit here
    recompiles these four in a few seconds, not the mesher.
    """

    def wrap(f):
        dispatcher = nb.njit(**options)(f)
        if isinstance(dispatcher, CPUDispatcher):  # not under NUMBA_DISABLE_JIT
            dispatcher.enable_caching()
        return dispatcher

    return wrap


@_kernel(parallel=True)
def affine(x: np.ndarray, w: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``out[i, j] = b[j] + sum_k x[i, k] w[k, j]``, the terms added in ascending ``k``.

    A zero input adds nothing and is skipped (after a ReLU, half of them).
    """
    n, n_in = x.shape
    n_out = w.shape[1]
    out = np.empty((n, n_out), dtype=w.dtype)
    for i in nb.prange(n):
        for j in range(n_out):
            out[i, j] = b[j]
        for k in range(n_in):
            xik = x[i, k]
            if xik != 0.0:
                for j in range(n_out):
                    out[i, j] += xik * w[k, j]
    return out


@_kernel(parallel=True)
def input_grad(g: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``out[i, k] = sum_j g[i, j] w[k, j]`` (the gradient of a layer's input), ascending ``j``."""
    n, n_out = g.shape
    n_in = w.shape[0]
    wt = np.ascontiguousarray(w.T)  # rows over k: the inner loop runs along memory
    out = np.zeros((n, n_in), dtype=w.dtype)
    for i in nb.prange(n):
        for j in range(n_out):
            gij = g[i, j]
            if gij != 0.0:
                for k in range(n_in):
                    out[i, k] += gij * wt[j, k]
    return out


@_kernel(parallel=True)
def weight_grad(x: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``dw[k, j] = sum_i x[i, k] g[i, j]`` and ``db[j] = sum_i g[i, j]``, ascending ``i``.

    A thread owns whole rows of ``dw`` (row ``n_in`` stands for ``db``): the sum over the
    samples is never split, whatever the thread count.
    """
    n, n_in = x.shape
    n_out = g.shape[1]
    xt = np.ascontiguousarray(x.T)
    dw = np.zeros((n_in, n_out), dtype=g.dtype)
    db = np.zeros(n_out, dtype=g.dtype)
    for k in nb.prange(n_in + 1):
        if k < n_in:
            for i in range(n):
                xki = xt[k, i]
                if xki != 0.0:
                    for j in range(n_out):
                        dw[k, j] += xki * g[i, j]
        else:
            for i in range(n):
                for j in range(n_out):
                    db[j] += g[i, j]
    return dw, db


#: ln 2 in two parts, the first with 11 trailing zero bits fewer than a double holds (fdlibm's):
#: ``k * _LN2_HI`` is exact for every exponent ``k`` of a double.
_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
_INV_LN2 = 1.44269504088896338700e00


@_kernel()
def exp(x: float) -> float:
    """``e**x`` in additions, multiplications and a division only, within two ulps: the same
    bits on every CPU, where libm's ``exp`` has variants by CPU (glibc's without FMA rounds
    about one argument in 1,500 otherwise, measured). ``x = k ln 2 + r``, ``|r| <= ln(2) / 2``,
    ``e**r`` by its Taylor series to the 13th power (the rest below 5e-18), times ``2**k``."""
    if x != x:
        return x
    if x > 709.782712893384:
        return math.inf
    if x < -745.1332191019412:
        return 0.0
    k = math.floor(x * _INV_LN2 + 0.5)
    r = (x - k * _LN2_HI) - k * _LN2_LO
    term = 1.0
    for n in range(13, 0, -1):  # Horner: 1 + r (1 + r/2 (1 + r/3 (...)))
        term = 1.0 + term * r / n
    return math.ldexp(term, int(k))


@_kernel()
def log(x: float) -> float:
    """The natural logarithm in additions, multiplications and a division only, within two
    ulps (see :func:`exp`): ``x = m 2**e``, ``sqrt(1/2) <= m < sqrt(2)``, ``ln m = 2 atanh(s)``,
    ``s = (m - 1) / (m + 1)``, ``|s| <= 0.172``, by its series to ``s**23`` (the rest below
    1e-18)."""
    if not x > 0.0:
        return math.nan if x != 0.0 else -math.inf
    if x == math.inf:
        return x
    m, e = math.frexp(x)  # 0.5 <= m < 1, exact
    if m < 0.7071067811865476:
        m *= 2.0
        e -= 1
    f = m - 1.0  # exact (Sterbenz)
    s = f / (2.0 + f)
    s2 = s * s
    series = 0.0
    for n in range(23, 1, -2):  # 1/3 + s2 (1/5 + s2 (...)) from the top
        series = (series * s2) + 1.0 / n
    log_m = 2.0 * s + 2.0 * s * (s2 * series)
    return e * _LN2_HI + (log_m + e * _LN2_LO)


@_kernel()
def log_softmax(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(log p, p)`` in float64 of every row of logits ``z`` (softmax shifted by the row's
    maximum; the row's sum of exponentials in index order).

    ``exp`` and ``log`` are this module's, not libm's (:func:`exp`); every ``exp`` is taken in
    the loop of that sum, which LLVM does not vectorise (that would reorder it).
    """
    n, m = z.shape
    logp = np.empty((n, m))
    p = np.empty((n, m))
    for i in range(n):
        top = np.float64(z[i, 0])
        for j in range(1, m):
            top = max(top, np.float64(z[i, j]))
        total = 0.0
        for j in range(m):
            e = exp(np.float64(z[i, j]) - top)
            p[i, j] = e
            total += e
        lse = top + log(total)
        for j in range(m):
            logp[i, j] = np.float64(z[i, j]) - lse
            p[i, j] /= total
    return logp, p


# ------------------------------------------------------------------------------ networks


def linear_init(
    rng: np.random.Generator, n_in: int, n_out: int, dtype: type = np.float32
) -> tuple[np.ndarray, np.ndarray]:
    """A layer drawn as ``torch.nn.Linear`` draws it, ``U(-1/sqrt(n_in), 1/sqrt(n_in))`` for the
    weights, then the biases; by numpy's generator, which is the same on every CPU."""
    bound = 1.0 / math.sqrt(n_in)
    w = (rng.random((n_in, n_out)) * 2.0 - 1.0) * bound
    b = (rng.random(n_out) * 2.0 - 1.0) * bound
    return w.astype(dtype), b.astype(dtype)


def init_layers(rng: np.random.Generator, sizes: list[int], dtype: type = np.float32) -> Layers:
    """Layers mapping ``sizes[0]`` inputs through the hidden sizes to ``sizes[-1]`` outputs."""
    return [linear_init(rng, a, b, dtype) for a, b in itertools.pairwise(sizes)]


def forward(layers: Layers, x: np.ndarray) -> list[np.ndarray]:
    """The input and every layer's output for inputs ``x (n, inputs)``: ReLU after all layers but
    the last; ``[-1]`` is the network's output."""
    acts = [np.ascontiguousarray(x, dtype=layers[0][0].dtype)]
    last = len(layers) - 1
    for k, (w, b) in enumerate(layers):
        h = affine(acts[-1], w, b)
        if k < last:
            np.maximum(h, 0.0, out=h)
        acts.append(h)
    return acts


def backward(layers: Layers, acts: list[np.ndarray], g_out: np.ndarray) -> Layers:
    """``(dw, db)`` per layer of a loss whose gradient at the output is ``g_out``, given the
    activations of :func:`forward`. A ReLU passes the gradient where its output is positive."""
    grads: Layers = []
    g = np.ascontiguousarray(g_out, dtype=layers[0][0].dtype)
    for k in range(len(layers) - 1, -1, -1):
        grads.append(weight_grad(acts[k], g))
        if k > 0:
            g = input_grad(g, layers[k][0])
            g *= acts[k] > 0.0
    return grads[::-1]


# ------------------------------------------------------------------------------ optimisers


class Adam:
    """``torch.optim.Adam``'s update (no weight decay, no amsgrad) on numpy arrays in place, one
    elementwise operation at a time: ``m = beta1 m + (1 - beta1) g``, ``v = beta2 v +
    (1 - beta2) g^2``, ``p -= lr / (1 - beta1^t) * m / (sqrt(v) / sqrt(1 - beta2^t) + eps)``."""

    def __init__(
        self,
        params: list[np.ndarray],
        lr: float = 1e-3,
        betas: tuple[float, float] = (0.9, 0.999),
        eps: float = 1e-8,
    ) -> None:
        self.params, self.lr, self.betas, self.eps = params, lr, betas, eps
        self.m = [np.zeros_like(p) for p in params]
        self.v = [np.zeros_like(p) for p in params]
        self.t = 0

    def step(self, grads: list[np.ndarray]) -> None:
        beta1, beta2 = self.betas
        self.t += 1
        step_size = self.lr / (1.0 - beta1**self.t)
        bias_correction2_sqrt = math.sqrt(1.0 - beta2**self.t)
        for p, g, m, v in zip(self.params, grads, self.m, self.v, strict=True):
            m *= beta1
            m += (1.0 - beta1) * g
            v *= beta2
            v += (1.0 - beta2) * g * g
            denom = np.sqrt(v) / bias_correction2_sqrt + self.eps
            p -= step_size * m / denom


class SGD:
    """Plain gradient descent, ``p -= lr * g``, in place."""

    def __init__(self, params: list[np.ndarray], lr: float = 1e-3) -> None:
        self.params, self.lr = params, lr

    def step(self, grads: list[np.ndarray]) -> None:
        for p, g in zip(self.params, grads, strict=True):
            p -= self.lr * g


def flat(layers: Layers) -> list[np.ndarray]:
    """The arrays of a network (or of its gradients) in the optimisers' order."""
    return [a for layer in layers for a in layer]


@contextlib.contextmanager
def threads(n: int) -> Iterator[None]:
    """The kernels on ``n`` threads (at most numba's pool) inside the block: speed only, the
    results are the same with any number (module docstring)."""
    before = nb.get_num_threads()
    nb.set_num_threads(max(1, min(int(n), nb.config.NUMBA_NUM_THREADS)))
    try:
        yield
    finally:
        nb.set_num_threads(before)
