"""Fits and statistics on a 10^5-bridge sample, each beside the obvious alternative.

The sample: 500 configurations of 200 bridges; linear-bridge sizes from P(n) ∝ e^{-0.46 n}
(n >= 2), all-bridge sizes from P(n) ∝ n^{-2.6} (n >= 7, exact inversion), R_n ∝ (n-1)^0.6
and Θ with <Θ²> from Eq. 1 (a, σ0, σ_eq = 0.4, 0.5, 0.3). Alternatives: scipy.optimize on the
raw per-bridge likelihood (for the MLEs), a Python-loop histogram + numpy.polyfit (LSQ and the
distributions), scipy.optimize.curve_fit from one start (Eq. 1). "agree" compares the values.
Bootstraps resample the 500 configurations; the alternative bootstrap is the alternative fit
in the same loop, timed on a few replicates and scaled to the same count.

    python benchmarks/bench_fits.py
"""

from __future__ import annotations

from collections import Counter

import numpy as np
from scipy import optimize, special

from bridges import fits, stats

if __package__ in (None, ""):
    from common import best_time, header
else:
    from .common import best_time, header

CONFIGURATIONS, PER_CONFIGURATION = 500, 200
N_BOOT = 200
MIN_COUNT = 30  # bridges per size for R_n
ALPHA, TAU, NU = 0.46, 2.6, 0.6
A, SIGMA0, SIGMA_EQ = 0.4, 0.5, 0.3


def power_law_sample(tau, n_min, size, rng):
    n = np.arange(n_min, n_min + 10**5)
    survival = special.zeta(tau, n) / special.zeta(tau, n_min)
    u = 1.0 - rng.random(size)
    k = np.searchsorted(-survival, -u, side="right")
    out = n_min + k - 1
    tail = k == len(n)
    out[tail] = np.floor(0.5 + (u[tail] * special.zeta(tau, n_min) * (tau - 1))
                         ** (-1 / (tau - 1)))
    return out


def make_tables(seed=0):
    rng = np.random.default_rng(seed)
    tables = []
    for _ in range(CONFIGURATIONS):
        size = 1 + rng.geometric(-np.expm1(-ALPHA), PER_CONFIGURATION)
        rms_theta = np.sqrt(fits.theta2(size - 1.0, A, SIGMA0, SIGMA_EQ))
        tables.append({
            "size": size,
            "kind": np.full(PER_CONFIGURATION, "linear"),
            "theta": rms_theta * rng.standard_normal(PER_CONFIGURATION),
            "end_to_end": (size - 1) ** NU * rng.lognormal(0.0, 0.15, PER_CONFIGURATION),
            "base_extension": rng.gamma(3.0, 0.5, PER_CONFIGURATION),
            "all_size": power_law_sample(TAU, 7, PER_CONFIGURATION, rng),
        })
    return tables


# ------------------------------------------------------------------------- alternatives
def raw_exponential_mle(sizes, n_min=2, n_max=None):
    """scipy.optimize.minimize on the per-bridge log-likelihood (sum over every bridge)."""
    sizes = sizes[(sizes >= n_min) & ((n_max is None) | (sizes <= (n_max or 0)))]
    support = np.arange(n_min, (n_max or n_min + 2000) + 1)

    def minus_log_likelihood(p):
        return -np.sum(-p[0] * sizes - special.logsumexp(-p[0] * support))

    return optimize.minimize(minus_log_likelihood, [1.0], method="Nelder-Mead",
                             options={"xatol": 1e-8, "fatol": 1e-10}).x[0]


def raw_power_law_mle(sizes, n_min=7):
    sizes = sizes[sizes >= n_min]

    def minus_log_likelihood(p):
        return -np.sum(-p[0] * np.log(sizes) - np.log(special.zeta(p[0], n_min)))

    return optimize.minimize(minus_log_likelihood, [2.0], method="Nelder-Mead",
                             options={"xatol": 1e-8, "fatol": 1e-10}).x[0]


def loop_exponential_lsq(sizes, n_min=2):
    counts = Counter()
    for n in sizes.tolist():
        if n >= n_min:
            counts[n] += 1
    total = sum(counts.values())
    n = np.array(sorted(counts), dtype=float)
    return -np.polyfit(n, np.log([counts[k] / total for k in sorted(counts)]), 1)[0]


def loop_size_distribution(sizes):
    counts = Counter(sizes.tolist())
    total = sum(counts.values())
    return {n: counts[n] / total for n in range(2, int(max(counts)) + 1)}


def loop_mean_square(sizes, values):
    sums, counts = {}, {}
    for n, v in zip(sizes.tolist(), values.tolist(), strict=True):
        sums[n] = sums.get(n, 0.0) + v * v
        counts[n] = counts.get(n, 0) + 1
    return {n: sums[n] / counts[n] for n in sorted(sums) if counts[n] >= 2}


def curve_fit_theta2(s, y, sigma):
    def model(s, a, sigma0, sigma_eq):
        x = a * s
        return (2 * sigma_eq**2 * (x - 1 + np.exp(-x)) / x**2
                + (sigma0**2 - sigma_eq**2) * (1 - np.exp(-x)) ** 2 / x**2)

    return optimize.curve_fit(model, s, y, p0=[1.0, 0.5, 0.5], sigma=sigma,
                              absolute_sigma=True, bounds=(1e-9, np.inf))[0][0]


# ------------------------------------------------------------------------------- driver
def main() -> None:
    tables = make_tables()
    sizes = stats.column(tables, "size", "linear")
    all_sizes = np.concatenate([t["all_size"] for t in tables])
    per_config = stats.by_configuration(tables, "size", "linear")
    all_per_config = [t["all_size"] for t in tables]
    ms_theta = stats.mean_square(tables, "theta")
    ms_r = stats.mean_square(tables, "end_to_end", min_count=MIN_COUNT)
    keep = ms_theta.n <= 10

    def nu_of(configurations):
        # the package's recipe (unweighted, as the loop's polyfit), same sizes as the loop
        return fits.nu(configurations, min_count=MIN_COUNT)

    def theta2_of(configurations):
        m = stats.mean_square(configurations, "theta")
        m_keep = m.n <= 10
        return fits.fit_theta2(m.links[m_keep], m.mean_square[m_keep],
                               weights=m.mean_square_err[m_keep] ** -2.0)

    def alt_nu(configurations):
        pooled = {k: np.concatenate([c[k] for c in configurations]) for k in ("size",
                                                                               "end_to_end")}
        ms = loop_mean_square(pooled["size"], pooled["end_to_end"])
        ms = {n: v for n, v in ms.items() if np.sum(pooled["size"] == n) >= MIN_COUNT}
        n = np.array(list(ms))
        return np.polyfit(np.log(n - 1), 0.5 * np.log(list(ms.values())), 1)[0]

    def alt_theta2(configurations):
        pooled = {k: np.concatenate([c[k] for c in configurations]) for k in ("size", "theta")}
        ms = loop_mean_square(pooled["size"], pooled["theta"])
        n = np.array([k for k in ms if k <= 10])
        return curve_fit_theta2(n - 1.0, np.array([ms[k] for k in n]),
                                ms_theta.mean_square_err[keep][: len(n)])

    rows = [
        ("exponential mle, n>=2", lambda: fits.exponential(sizes),
         "minimize raw likelihood", lambda: raw_exponential_mle(sizes),
         (fits.exponential, per_config, {}), raw_exponential_mle),
        ("exponential mle, 2..10", lambda: fits.exponential(sizes, n_max=10),
         "minimize raw likelihood", lambda: raw_exponential_mle(sizes, n_max=10),
         (fits.exponential, per_config, {"n_max": 10}),
         lambda s: raw_exponential_mle(s, n_max=10)),
        ("exponential lsq", lambda: fits.exponential(sizes, method="lsq"),
         "loop histogram+polyfit", lambda: loop_exponential_lsq(sizes),
         (fits.exponential, per_config, {"method": "lsq"}), loop_exponential_lsq),
        ("power_law mle, n>=7", lambda: fits.power_law(all_sizes),
         "minimize raw likelihood", lambda: raw_power_law_mle(all_sizes),
         (fits.power_law, all_per_config, {}), raw_power_law_mle),
        ("power_law lsq", lambda: fits.power_law(all_sizes, method="lsq"), None, None,
         (fits.power_law, all_per_config, {"method": "lsq"}), None),
        ("scaling nu (stats+fit)", lambda: nu_of(tables),
         "loop moments+polyfit", lambda: alt_nu(tables), (nu_of, tables, {}), alt_nu),
        ("fit_theta2 (stats+fit)", lambda: theta2_of(tables),
         "loop moments+curve_fit", lambda: alt_theta2(tables), (theta2_of, tables, {}),
         alt_theta2),
    ]
    print(header(f"fits: {CONFIGURATIONS * PER_CONFIGURATION} bridges "
                 f"({CONFIGURATIONS} configurations), bootstrap {N_BOOT} replicates"))
    print(f"{'fit':<24} {'bridges [s]':>11} {'alternative':<24} {'alt [s]':>9} "
          f"{'speed-up':>8} {'value':>8} {'alt value':>9}  {'bootstrap [s]':>13} "
          f"{'alt boot [s]':>12}  boot stderr / analytic")
    rng = np.random.default_rng(1)
    for name, ours, alt_name, alt, (boot_fit, boot_data, boot_kwargs), alt_boot in rows:
        seconds = best_time(ours, 3)
        value = ours().value
        estimate = ours()
        boot_seconds = best_time(
            lambda f=boot_fit, d=boot_data, k=boot_kwargs: fits.bootstrap(f, d, N_BOOT, seed=2,
                                                                          **k), 1)
        boot = fits.bootstrap(boot_fit, boot_data, N_BOOT, seed=2, **boot_kwargs)
        if alt is None:
            alt_text = f"{'-':<24} {'-':>9} {'-':>8} {value:>8.4f} {'-':>9}"
            alt_boot_text = "-"
        else:
            alt_seconds = best_time(alt, 3 if seconds < 1 else 1)
            alt_text = (f"{alt_name:<24} {alt_seconds:>9.4f} {alt_seconds / seconds:>7.0f}x "
                        f"{value:>8.4f} {alt():>9.4f}")
            # a few replicates of the alternative in the same resampling loop, scaled
            picks = [rng.integers(0, len(boot_data), len(boot_data)) for _ in range(5)]
            if isinstance(boot_data[0], dict):
                samples = [[boot_data[k] for k in p] for p in picks]
            else:
                samples = [np.concatenate([boot_data[k] for k in p]) for p in picks]
            per_replicate = min(best_time(lambda s=s, f=alt_boot: f(s), 1) for s in samples)
            alt_boot_text = f"~{per_replicate * N_BOOT:.2f}"
        print(f"{name:<24} {seconds:>11.4f} {alt_text}  {boot_seconds:>13.3f} "
              f"{alt_boot_text:>12}  {boot.stderr / estimate.stderr:.2f}")
    print()
    print(f"{'statistic':<28} {'bridges [s]':>11} {'python loop [s]':>15} {'speed-up':>8}")
    for name, ours, alt in [
        ("size_distribution (P(n))", lambda: stats.size_distribution(tables),
         lambda: loop_size_distribution(sizes)),
        ("mean_square (R_n)", lambda: stats.mean_square(tables, "end_to_end"),
         lambda: loop_mean_square(sizes, stats.column(tables, "end_to_end", "linear"))),
    ]:
        seconds, alt_seconds = best_time(ours, 3), best_time(alt, 3)
        print(f"{name:<28} {seconds:>11.4f} {alt_seconds:>15.4f} "
              f"{alt_seconds / seconds:>7.0f}x")
    for name, call in [
        ("conditional p(b|n), 20 bins", lambda: stats.conditional(tables, "base_extension")),
        ("pooled p(b) vs b/<b>", lambda: stats.pooled(tables, "base_extension",
                                                      scale_by_mean=True)),
        ("ccdf of b", lambda: stats.ccdf(stats.column(tables, "base_extension", "linear"))),
    ]:
        print(f"{name:<28} {best_time(call, 3):>11.4f} {'-':>15} {'-':>8}")
    print(f"truth: α={ALPHA}, τ={TAU}, ν={NU}, a={A}; <Θ²> fit over n=2..10 (s=n-1); "
          f"R_n fit over all n; ν from {int(ms_r.n.size)} sizes.")
    print("'alt boot' = per-replicate time of the alternative fit (5 replicates) x "
          f"{N_BOOT}. Last column: bootstrap stderr / analytic stderr (iid bridges: ~1).")


if __name__ == "__main__":
    main()
