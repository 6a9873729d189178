"""Two-layer NN (10)–(13), its gradient (15)–(16)/(44) and the tuning laws (43) (§2.3, §3.3).

Thresholds are the first rows of the weight matrices, with a '1' placed first in the
input and in the hidden-layer output (§2.3): Ŵ ∈ R^{(N_h+1)×m}, V̂ ∈ R^{(n+1)×N_h}.
"""

from __future__ import annotations

import sympy as sp


def sigmoid(z):
    """(10b)."""
    return 1 / (1 + sp.exp(-z))


def augment(v: sp.Matrix) -> sp.Matrix:
    """Place a '1' first (§2.3)."""
    return sp.Matrix.vstack(sp.Matrix([[1]]), v)


def hidden(V: sp.Matrix, x_aug: sp.Matrix) -> sp.Matrix:
    """σ(Vᵀx), augmented with a leading 1."""
    return augment((V.T * x_aug).applyfunc(sigmoid))


def net(W: sp.Matrix, V: sp.Matrix, x: sp.Matrix) -> sp.Matrix:
    """(11)/(13): y = Wᵀσ(Vᵀx) with both augmentations."""
    return W.T * hidden(V, augment(x))


def sigmoid_slope(s: sp.Matrix) -> sp.Matrix:
    """dσ/dz = σ(1 − σ) of (10b), entrywise, from the values s = σ(z)."""
    return s.applyfunc(lambda si: si * (1 - si))


def sigma_prime_of(slope: sp.Matrix) -> sp.Matrix:
    """(44), conformed to the augmented hidden layer: ∂[1; σ(z)]/∂z, whose first row is zero:
    an (N_h+1)×N_h matrix [0; diag{σ}(I − diag{σ})], from the slopes σ(1 − σ)."""
    return sp.Matrix.vstack(sp.zeros(1, slope.rows), sp.diag(*slope))


def sigma_prime(V: sp.Matrix, x_aug: sp.Matrix) -> sp.Matrix:
    """(44) at z = V̂ᵀx."""
    return sigma_prime_of(sigmoid_slope((V.T * x_aug).applyfunc(sigmoid)))


def tuning(What, Vhat, x_aug, ec, F, G, kappa, ec_norm, sig_hat=None, sig_prime=None, stage=None):
    """(43a)–(43b) with the gradient of (44); σ̂, σ̂' may be passed in (algebra checks).

    Formed as Ŵ̇ = [F(σ̂ − σ̂′V̂ᵀx)]e_cᵀ − κ‖e_c‖FŴ and V̂̇ = [Gx][σ̂′ᵀŴe_c]ᵀ − κ‖e_c‖GV̂ (the
    audit checks them against (43) as printed); stage (e.g. Stages.define) names the bracketed
    vectors so that each is formed once, not once per weight."""
    stage = stage or (lambda _name, value: value)
    sig_hat = hidden(Vhat, x_aug) if sig_hat is None else sig_hat
    sig_prime = sigma_prime(Vhat, x_aug) if sig_prime is None else sig_prime
    Fu = stage("F_u", F * (sig_hat - sig_prime * (Vhat.T * x_aug)))
    Gx = stage("G_x", G * x_aug)
    back = stage("backprop", sig_prime.T * (What * ec))  # σ̂′ᵀŴe_c
    W_dot = Fu * ec.T - kappa * ec_norm * (F * What)
    V_dot = Gx * back.T - kappa * ec_norm * (G * Vhat)
    return W_dot, V_dot


def scale_matrix(scale) -> sp.Matrix:
    """D = diag(1/h_1, …, 1/h_k) of an input scaling h (each h_i > 0, as exact rationals of the numbers given): the
    net's input is x_s = D·x, each entry of x divided by its h_i."""
    return sp.diag(*[1 / sp.nsimplify(h, rational=True) for h in scale])


def scaled(x: sp.Matrix, scale=None) -> sp.Matrix:
    """x_s = D·x (:func:`scale_matrix`), or x itself when `scale` is None (the paper's unscaled input)."""
    return x if scale is None else scale_matrix(scale) * x


def nn_input(nu: sp.Matrix, nu_c: sp.Matrix, nu_c_dot: sp.Matrix, scale=None) -> sp.Matrix:
    """(27), augmented: x = [1, νᵀ, ν_cᵀ, ν̇_cᵀ]ᵀ ∈ R^7; with an input scaling h (a controller option, not the
    paper's) the entries after the leading 1 are divided by h: [1, (D[ν; ν_c; ν̇_c])ᵀ]ᵀ, so the net is
    Wᵀσ(Vᵀ[1; Dx]) and the tuning laws (43) see the same scaled input."""
    return augment(scaled(sp.Matrix.vstack(nu, nu_c, nu_c_dot), scale))
