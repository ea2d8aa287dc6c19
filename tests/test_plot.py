"""bridges.plot: each panel draws what it is given, and refuses what it cannot draw."""

import dataclasses
from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.patches import Circle
from mpl_toolkits.mplot3d.art3d import Poly3DCollection
from scenes import Scene, zigzag_chain

import bridges as br
from bridges import fits, plot, stats
from bridges._format import value_with_error
from bridges.imaging import Blur, segmentation_stages

TOL = 1e-6


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def sizes():
    rng = np.random.default_rng(5)
    return 2 + rng.geometric(1 - np.exp(-0.5), size=3000) - 1


@pytest.fixture(scope="module")
def chain():
    scene = Scene()
    zigzag_chain(scene, 5, heading=0.6)
    packing = scene.packing()
    bs = br.find_bridges(packing, tol=TOL)
    return packing, bs


def _legend(ax):
    return [text.get_text() for text in ax.get_legend().get_texts()]


def _table(sizes, kind="linear", **columns):
    return {"size": sizes, "kind": np.full(len(sizes), kind), **columns}


# ---------------------------------------------------------------------------- P(n)
def test_size_distribution_draws_points_and_the_fit_over_its_range(sizes):
    distribution = stats.size_distribution(_table(sizes))
    fit = fits.exponential(sizes, n_max=10)
    ax = plot.size_distribution(distribution, fit)
    assert ax.get_yscale() == "log" and ax.get_xscale() == "linear"
    line = ax.lines[-1]
    assert line.get_xdata().min() == 2 and line.get_xdata().max() == 10
    # the law, normalised over 2..10, scaled by the share of bridges it used
    share = fit.n_used / distribution.total
    np.testing.assert_allclose(
        line.get_ydata(), share * np.exp(fit.params["log_norm"] - fit.value * np.arange(2, 11)))
    legend = _legend(ax)
    assert any(value_with_error(fit.value, fit.stderr) in text and "α" in text
               for text in legend)
    assert any(f"({distribution.total})" in text for text in legend)
    assert ax.get_xlabel() == "bridge size $n$" and "lin" in ax.get_ylabel()


def test_size_distribution_lower_error_bars_stay_above_zero():
    # few bridges: the bars of the rare sizes would reach zero
    distribution = stats.size_distribution(_table([2, 2, 2, 3, 3, 5, 9]))
    ax = plot.size_distribution(distribution)
    bars = ax.containers[0].lines[2][0].get_segments()
    lows = np.array([segment[:, 1].min() for segment in bars])
    assert np.all(lows > 0)
    # zero-count sizes are not drawn on the log axis
    points = ax.containers[0].lines[0]
    assert sorted(points.get_xdata()) == [2, 3, 5, 9]


def test_power_law_on_log_log_axes_with_a_quoted_bootstrap_error(sizes):
    distribution = stats.size_distribution(_table(sizes), kind="all")
    fit = fits.power_law(sizes, n_min=4)
    ax = plot.size_distribution(distribution, fit, log_x=True, error=0.123)
    assert ax.get_xscale() == "log"
    assert ax.lines[-1].get_xdata().min() == pytest.approx(4)
    assert ax.lines[-1].get_xdata().max() == pytest.approx(sizes.max())
    assert any("τ" in text and "± 0.12" in text for text in _legend(ax))
    interval = plot.size_distribution(distribution, fit, log_x=True, error=(1.5, 2.5))
    assert any("interval 1.5–2.5" in text for text in _legend(interval))


def test_log_log_p_of_n_is_log_binned_unless_asked_not_to(sizes):
    distribution = stats.size_distribution(_table(sizes), kind="all")
    binned = plot.size_distribution(distribution, log_x=True)
    drawn = binned.containers[0].lines[0].get_xdata()
    np.testing.assert_allclose(drawn, stats.log_binned(distribution).n)
    assert any("log bins" in text for text in _legend(binned))
    every = plot.size_distribution(distribution, log_x=True, log_bins=False)
    assert sorted(every.containers[0].lines[0].get_xdata()) == \
        distribution.n[distribution.p > 0].tolist()


def test_size_distribution_refuses_what_it_cannot_draw(sizes):
    distribution = stats.size_distribution(_table(sizes))
    with pytest.raises(TypeError, match="SizeDistribution"):
        plot.size_distribution(sizes)
    with pytest.raises(TypeError, match="Fit"):
        plot.size_distribution(distribution, 0.5)
    other = fits.scaling(np.arange(1.0, 5.0), np.arange(1.0, 5.0) ** 0.6, weights=None)
    with pytest.raises(ValueError, match="exponential"):
        plot.size_distribution(distribution, other)
    more = fits.exponential(np.concatenate([sizes, sizes]))
    with pytest.raises(ValueError, match="not of the same bridges"):
        plot.size_distribution(distribution, more)
    _, ax3d = plt.subplots(subplot_kw={"projection": "3d"})
    with pytest.raises(ValueError, match="2-D Axes"):
        plot.size_distribution(distribution, ax=ax3d)
    with pytest.raises(TypeError, match="Axes"):
        plot.size_distribution(distribution, ax="left")


# ---------------------------------------------------------------------------- p(.|n)
def test_conditional_draws_one_line_per_size_in_degrees():
    rng = np.random.default_rng(1)
    sizes = np.repeat([2, 3, 4], 200)
    theta = np.abs(rng.normal(0.35, 0.15, size=len(sizes)))
    table = _table(sizes, theta=theta)
    histograms = stats.conditional(table, "theta", bins=12, range=(0, np.pi / 2))
    pooled = stats.pooled(table, "theta", bins=12, range=(0, np.pi / 2))
    ax = plot.conditional(histograms, name=r"\Theta", pooled=pooled, angle=True,
                          sizes=[2, 4])
    assert len(ax.containers) == 2
    x = ax.containers[0].lines[0].get_xdata()
    np.testing.assert_allclose(x, np.degrees(histograms.centres))
    # densities per degree still integrate to one
    y = ax.containers[0].lines[0].get_ydata()
    assert np.sum(y) * (x[1] - x[0]) == pytest.approx(1.0, abs=1e-9)
    legend = _legend(ax)
    assert sorted(legend) == ["all n (600)", "n = 2 (200)", "n = 4 (200)"]
    assert "deg" in ax.get_xlabel() and ax.get_ylabel().startswith(r"$p(\Theta|n)$")
    with pytest.raises(ValueError, match="no histogram for sizes"):
        plot.conditional(histograms, name="b", sizes=[7])
    with pytest.raises(TypeError, match="ConditionalHistograms"):
        plot.conditional(pooled, name="b")


# ---------------------------------------------------------------------------- Eq. 1
def test_theta2_draws_points_and_the_eq1_curve_against_n():
    rng = np.random.default_rng(2)
    n = np.repeat(np.arange(2, 11), 400)
    spread = np.sqrt(fits.theta2(n - 1, 0.4, 0.5, 0.3))
    table = _table(n, theta=rng.normal(0.0, spread))
    moments = stats.mean_square(table, "theta")
    fit = fits.fit_theta2(moments.links, moments.mean_square,
                          weights=moments.mean_square_err ** -2.0)
    ax = plot.theta2(moments, fit, error=(0.3, 0.5))
    curve = ax.lines[-1]
    assert curve.get_xdata().min() == pytest.approx(2) and curve.get_xdata().max() == \
        pytest.approx(10)
    assert any(text.startswith("Eq. 1: a =") and "interval 0.3–0.5" in text
               for text in _legend(ax))
    assert "rad" in ax.get_ylabel()
    assert plot.theta2(moments, marker="s").lines[0].get_marker() == "s"
    with pytest.raises(ValueError, match=r"Eq\. 1 fit"):
        plot.theta2(moments, fits.exponential([2, 3, 3, 4]))
    with pytest.raises(TypeError, match="SizeMoments"):
        plot.theta2(table)


# ---------------------------------------------------------------------------- bridges
def test_bridge_3d_draws_members_base_and_backbone(chain):
    packing, bs = chain
    bridge = bs[0]
    ax = plot.bridge_3d(packing, bridge)
    spheres = [c for c in ax.collections if isinstance(c, Poly3DCollection)]
    assert len(spheres) == bridge.size + bridge.n_base == 12
    assert len(ax.lines) == len(bridge.backbone) == 4
    legend = _legend(ax)
    assert legend == ["members (5)", "base (7)", "backbone (4 bonds)"]
    assert ax.get_zlabel() == "z (d)"


def test_backbone_view_links_members_to_their_base(chain):
    packing, bs = chain
    bridge = bs[0]
    ax = plot.bridge_3d(packing, bridge, spheres=False, triplets=bs.supports.triplets)
    assert not [c for c in ax.collections if isinstance(c, Poly3DCollection)]
    # two supports under each end member, one under each interior one
    assert len(ax.lines) == len(bridge.backbone) + bridge.size + 2
    with pytest.raises(ValueError, match="triplets must have shape"):
        plot.bridge_3d(packing, bridge, triplets=np.zeros((3, 3), dtype=int))
    with pytest.raises(ValueError, match="3-D Axes"):
        plot.bridge_3d(packing, bridge, ax=plt.subplots()[1])


def test_bridge_3d_across_the_periodic_boundary_stays_whole():
    scene = Scene()
    zigzag_chain(scene, 7, heading=0.6)
    free = scene.packing()
    middle = (free.centres[:, :2].min(0) + free.centres[:, :2].max(0)) / 2
    wrapped = scene.packing(box=(6.0, 6.0), shift=(-middle[0], -middle[1], 0.0))
    bridge = br.find_bridges(wrapped, tol=TOL)[0]
    ax = plot.bridge_3d(wrapped, bridge, spheres=False)
    for line in ax.lines:
        x, y, z = line.get_data_3d()
        assert np.hypot(np.diff(x), np.diff(y)) ** 2 + np.diff(z) ** 2 == pytest.approx(1.0)


def test_base_extension_drawings_show_b(chain):
    packing, bs = chain
    bridge = bs[0]
    top = plot.base_extension_top(packing, bridge)
    circles = [p for p in top.patches if isinstance(p, Circle)]
    assert len(circles) == bridge.n_base + bridge.size + 1
    assert circles[-1].get_radius() == pytest.approx(bridge.base_extension)
    assert any(f"b = {bridge.base_extension:.2f} d" == t.get_text() for t in top.texts)
    side = plot.bridge_3d(packing, bridge, vertical_axis=True)
    assert any(f"b = {bridge.base_extension:.2f} d" in t.get_text() for t in side.texts)
    wrong = dataclasses.replace(bridge, base_extension=2 * bridge.base_extension)
    with pytest.raises(ValueError, match="extension_axis='main-axis'"):
        plot.base_extension_top(packing, wrong)
    with pytest.raises(ValueError, match="extension_axis='main-axis'"):
        plot.bridge_3d(packing, wrong, vertical_axis=True)


# ---------------------------------------------------------------------------- slices
@pytest.fixture(scope="module")
def stages():
    truth = br.Packing([[0.0, 0.0, 0.0], [1.0, 0.0, 0.05], [0.5, 0.85, 0.0]], 0.5)
    scene = br.Scene(voxel_size=0.1, effects=[Blur(1.0)])
    origin, _ = scene.grid(truth.centres, truth.radii)
    return truth, segmentation_stages(br.render(truth, scene), 0.1, origin=origin)


def test_segmentation_steps_show_six_panels_and_the_centres(stages):
    truth, images = stages
    k = round((0.0 - images.origin[2]) / images.voxel_size)
    figure = plot.segmentation_steps(images, k, truth=truth, found=truth)
    panels = [ax for ax in figure.axes if ax.get_title()]
    assert len(panels) == 6
    assert [ax.get_title()[:3] for ax in panels] == ["(a)", "(b)", "(c)", "(d)", "(e)", "(f)"]
    # three true and three recovered cross-sections in the last panel, view unchanged
    assert sum(isinstance(p, Circle) for p in panels[5].patches) == 6
    assert panels[5].get_xlim() == panels[0].get_xlim()
    assert _legend(panels[5]) == ["true", "recovered"]
    # the extent is in the packing's coordinates
    x0 = panels[0].get_xlim()[0]
    assert x0 == pytest.approx(images.origin[0] - 0.05)


def test_slices_refuse_bad_input(stages):
    truth, images = stages
    with pytest.raises(ValueError, match="slice index"):
        plot.volume_slice(images.raw, images.raw.shape[0])
    with pytest.raises(ValueError, match="3-D"):
        plot.volume_slice(images.raw[0], 0)
    with pytest.raises(ValueError, match="integers"):
        plot.label_slice(images.distance, 0)
    with pytest.raises(ValueError, match="ridges has shape"):
        plot.label_slice(images.labels, 0, images.ridges[1:])
    with pytest.raises(TypeError, match="SegmentationStages"):
        plot.segmentation_steps(images.raw, 0)
    with pytest.raises(TypeError, match="Packing"):
        plot.slice_circles(plt.subplots()[1], truth.centres, 0.0)


# ---------------------------------------------------------------------------- style
def test_colours_and_descriptions():
    assert plot.colour(phi=0.6) == plot.colour(phi=0.601) != plot.colour(phi=0.62)
    assert plot.colour(system="mono") != plot.colour(system="poly")
    with pytest.raises(ValueError, match="no colour for phi"):
        plot.colour(phi=0.7)
    with pytest.raises(ValueError, match="exactly one"):
        plot.colour(phi=0.6, system="mono")
    ax = plot.describe(plt.subplots()[1], tol=1e-3, rule="lowest-centroid", configurations=20)
    assert ax.texts[-1].get_text() == "tol 0.001, lowest-centroid, 20 configurations"
    with pytest.raises(ValueError, match="nothing to describe"):
        plot.describe(ax)


def test_linear_share_draws_the_share_of_each_size():
    table = {"size": [2, 2, 3, 3, 12], "kind": ["linear", "linear", "linear", "complex",
                                                 "complex"]}
    share = stats.linear_share(table)
    ax = plot.linear_share(share, label="test")
    line = ax.lines[0]
    np.testing.assert_array_equal(line.get_xdata(), [2, 3, 12])
    np.testing.assert_array_equal(line.get_ydata(), [1.0, 0.5, 0.0])
    assert ax.get_xscale() == "log" and ax.get_legend() is not None
    with pytest.raises(TypeError, match="LinearShare"):
        plot.linear_share(table)


def test_end_to_end_draws_ln_r_against_ln_links_and_the_nu_line():
    sizes = np.repeat(np.arange(2, 9), 5)
    r = (sizes - 1.0) ** 0.6 * np.tile([0.9, 0.95, 1.0, 1.05, 1.1], 7)
    table = {"size": sizes, "kind": ["linear"] * len(sizes), "end_to_end": r}
    moments = stats.mean_square(table, "end_to_end")
    fit = fits.nu(table, min_count=2)
    ax = plot.end_to_end(moments, fit, error=0.01)
    points, line = ax.lines[0], ax.lines[-1]
    np.testing.assert_allclose(points.get_xdata(), np.log(np.arange(1, 8)))
    np.testing.assert_allclose(line.get_xdata()[[0, -1]], np.log([1, 7]))
    assert any("ν = " in t.get_text() for t in ax.get_legend().get_texts())
    with pytest.raises(ValueError, match="scaling fit"):
        plot.end_to_end(moments, fits.alpha({"size": sizes, "kind": ["linear"] * 35}))
    with pytest.raises(TypeError):
        plot.end_to_end(table)


def test_log_pdf_and_ccdf_of_scaled_base_extensions():
    rng = np.random.default_rng(3)
    table = {"size": [2] * 2000, "kind": ["linear"] * 2000,
             "base_extension": rng.exponential(0.8, 2000)}
    pooled = stats.pooled(table, "base_extension", bins=np.linspace(0, 4, 17),
                          scale_by_mean=True)
    fit = fits.exponential_tail(table, bins=np.linspace(0, 4, 17))
    ax = plot.log_pdf(pooled, fit, label="b")
    assert ax.get_yscale() == "log" and "langle" in ax.get_xlabel()
    assert ax.lines[-1].get_xdata()[0] == pytest.approx(1.0)  # the fit starts at its x_min
    assert np.all(ax.lines[0].get_ydata() > 0)
    with pytest.raises(ValueError, match="exponential tail"):
        plot.log_pdf(pooled, fits.alpha({"size": [2, 3, 3], "kind": ["linear"] * 3}))
    values = stats.column(table, "base_extension")
    ax = plot.ccdf(stats.ccdf(values), scale=values.mean(), label="b")
    assert ax.lines[0].get_xdata().max() == pytest.approx(values.max() / values.mean())
    with pytest.raises(TypeError):
        plot.ccdf(values)


def test_tornado_draws_the_largest_effects_on_top_with_their_error_bars():
    effects = [{"group": "measurement", "knob": "tol", "value": "0.02", "delta": 0.3,
                "delta_err": 0.03},
               {"group": "simulation", "knob": "MC", "value": "off", "delta": -0.1,
                "delta_err": 0.02},
               {"group": "simulation", "knob": "box", "value": "x2", "delta": 0.01,
                "delta_err": 0.01}]
    ax = plot.tornado(effects, label="α", default=0.64, top=2)
    bars = ax.patches
    assert len(bars) == 2 and bars[0].get_width() == pytest.approx(0.3)
    assert bars[0].get_y() > bars[1].get_y()  # the first effect is drawn on top
    assert "Δα from the default (0.64)" in ax.get_xlabel()


def test_tornado_panels_draw_each_quantity_in_order_and_leave_no_empty_panel():
    effects = [{"quantity": q, "group": "measurement", "knob": "tol", "value": "0.02",
                "delta": delta, "delta_err": 0.01}
               for q, delta in (("alpha", 0.3), ("tau", -0.2), ("nu", 0.1), ("z", 1.0))]
    figure = plot.tornado_panels(effects, ["tau", "alpha", "z", "nu"],
                                 labels={"alpha": "α", "tau": "τ", "z": "Z", "nu": "ν"},
                                 defaults={"alpha": 0.6, "tau": 2.0, "z": 4.5, "nu": 0.7})
    assert len(figure.axes) == 4  # two rows of three, the last two slots removed
    assert [ax.get_xlabel() for ax in figure.axes] == [
        "Δτ from the default (2)", "Δα from the default (0.6)", "ΔZ from the default (4.5)",
        "Δν from the default (0.7)"]
    assert figure.axes[0].patches[0].get_width() == pytest.approx(-0.2)


def test_describe_titles_the_legend_so_the_two_never_overlap(sizes):
    ax = plot.size_distribution(stats.size_distribution(_table(sizes)))
    plot.describe(ax, tol=1e-3, rule="lowest-centroid", configurations=3)
    assert ax.get_legend().get_title().get_text() == "tol 0.001, lowest-centroid, 3 configurations"
    assert not ax.texts  # nothing written in a corner where the legend could fall
    bare = plot.describe(plt.figure().gca(), tol=0.02)
    assert bare.texts[0].get_text() == "tol 0.02"


def test_size_distribution_panels_put_scans_above_simulations(sizes):
    def system(key, experiment, seed):
        rng = np.random.default_rng(seed)
        tables = [_table(sizes[rng.permutation(len(sizes))[:500]]) for _ in range(3)]
        return SimpleNamespace(key=key, label=key, colour="k", marker="o",
                               configurations=tables, experiment=experiment)

    systems = [system("simulation.0.58", False, 1), system("experiment.mono", True, 2)]
    estimates = {s.key: {q: br.recipe.estimate(q, s.configurations, n_boot=10)
                         for q in ("alpha", "tau")} for s in systems}
    figure = plot.size_distribution_panels(systems, estimates, tol=1e-3, scan_tols=[0.01],
                                           rule="lowest-centroid")
    axes = np.array(figure.axes).reshape(2, 3)
    assert axes[0, 0].get_title() == "(a) scans: linear bridges"
    assert axes[1, 1].get_title() == "(d) simulations: all bridges"
    # each panel holds its row's one system, its fit in the legend, its tolerance as title
    assert _legend(axes[0, 0])[1] == "experiment.mono"
    assert _legend(axes[1, 0])[0].startswith("α = ")
    assert axes[0, 0].get_legend().get_title().get_text().startswith("tol 0.01, ")
    assert axes[1, 1].get_legend().get_title().get_text() == (
        "tol 0.001, lowest-centroid, 3 configurations")
    assert axes[1, 1].get_xscale() == "log" and axes[1, 0].get_xscale() == "linear"


def test_tolerance_sweep_draws_each_rule_and_the_linear_bridges_of_one():
    rows = [SimpleNamespace(tol=tol, rule=rule, in_bridges=fraction,
                            linear_sizes=np.array([2, 2, 3, 4]) if tol < 0.01 else np.array([]))
            for tol in (1e-3, 1e-2) for rule, fraction in (("lowest-centroid", 0.8),
                                                          ("lowest-separation", 0.9))]
    figure = plot.tolerance_sweep(rows, control=0.1, control_tol=1e-3)
    left, right = figure.axes
    centroid, separation, control = left.lines
    np.testing.assert_array_equal(centroid.get_xdata(), [1e-3, 1e-2])
    np.testing.assert_array_equal(separation.get_ydata(), [0.9, 0.9])
    assert control.get_ydata()[0] == 0.1 and left.get_xscale() == "log"
    assert _legend(right) == ["tol 0.001"]  # a tolerance without linear bridges draws none
    assert right.get_title() == "linear bridges, lowest centroid"
