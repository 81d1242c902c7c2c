import numpy as np
import pytest
from scipy import stats

from swarm_isac.config import ConfigError, SystemConfig, build_config
from swarm_isac.env.seeding import BatchSeeds
from swarm_isac.isac import (
    Fading,
    SurveillanceRegion,
    clutter_intensity,
    detection_probability,
    draw_clutter,
    draw_detections,
    evaluate_links,
    normalise_power,
    sensing_crb,
    sensor_sinrs,
)
from swarm_isac.isac.detection import clutter_cap, detected_fusion
from swarm_isac.tracking import measure

REGION = SurveillanceRegion((20.0, 500.0), (0.1, 1.2), (-1.0, 2.0), (-5.0, 15.0))


def binomial_ok(hits: np.ndarray, p: np.ndarray, sigmas: float = 4.0) -> bool:
    """Every empirical rate (mean of ``hits`` over its first axis) within ``sigmas`` binomial
    standard errors of ``p``."""
    n = hits.shape[0]
    return bool(np.all(np.abs(hits.mean(axis=0) - p) <= sigmas * np.sqrt(p * (1 - p) / n)))


def test_swerling1_probability_values():
    p_fa = 1e-4
    assert detection_probability(np.array(0.0), p_fa, "swerling1") == p_fa  # noise alone
    assert detection_probability(np.array(1.0), p_fa, "swerling1") == pytest.approx(1e-2)
    assert detection_probability(np.array(99.0), 1e-2, "swerling1") == pytest.approx(10**-0.02)
    assert detection_probability(np.array(1e12), p_fa, "swerling1") > 1 - 1e-10
    sinr = np.logspace(-3, 6, 200)
    assert np.all(np.diff(detection_probability(sinr, p_fa, "swerling1")) > 0)
    batched = np.random.default_rng(0).exponential(10.0, (4, 3, 2))
    assert detection_probability(batched, p_fa, "swerling1").shape == (4, 3, 2)
    assert np.array_equal(detection_probability(batched, p_fa, "perfect"), np.ones((4, 3, 2)))
    with pytest.raises(ValueError, match="unknown model 'swerling3'"):
        detection_probability(batched, p_fa, "swerling3")


def test_detection_rate_matches_p_d():
    sinr = np.array([0.0, 1.0, 10.0, 100.0, 1e4])
    p_d = detection_probability(sinr, 1e-2, "swerling1")  # 0.01 .. 0.9995
    rng = BatchSeeds(3, 20000).spawn(1)[0]
    p = np.broadcast_to(p_d, (20000, 2, 5))
    hits = draw_detections(rng, *no_measurement(20000, 2, 5), p).sensor_detected
    assert binomial_ok(hits.reshape(40000, 5), p_d)
    assert not binomial_ok(hits.reshape(40000, 5), p_d[::-1])  # the test can fail


def no_measurement(b: int, s: int, k: int):
    """measurement, noise, sensor CRBs and weights that do not matter to which are detected."""
    return np.zeros((b, k, 4)), np.zeros((b, k, 4)), np.ones((b, s, k, 4)), np.full(s, 1 / s)


def slot_links(cfg: SystemConfig, batch: int, n_targets: int, seed: int):
    """A faded slot at random geometry: the report, the targets' states (B, K, 6), and the
    sensors' SINRs (B, S, K) and CRBs (B, S, K, 4)."""
    rng = np.random.default_rng(seed)
    uavs = cfg.uav_positions0 + rng.uniform(-20, 20, (batch, cfg.n_uavs, 3))
    truth = np.concatenate(
        [rng.uniform([20, -60, 30], [120, 60, 120], (batch, n_targets, 3)),
         rng.normal(0, 2, (batch, n_targets, 3))], axis=-1
    )  # fmt: skip
    shape = (batch, cfg.n_antennas, cfg.n_uavs + n_targets)
    beams = normalise_power(rng.normal(size=shape) + 1j * rng.normal(size=shape), cfg.power_w)
    fading = Fading.draw(rng, batch, cfg.n_uavs, n_targets)
    report = evaluate_links(cfg, uavs, truth[..., :3], beams, fading)
    sinr = sensor_sinrs(report)
    return report, truth, sinr, sensing_crb(sinr, cfg.kappas, cfg.bandwidth_hz, cfg.crb_sinr_power)


def test_perfect_detects_everything_with_todays_measurement():
    cfg = SystemConfig(n_uavs=3)
    report, truth, sinr, crbs = slot_links(cfg, 6, 2, seed=1)
    assert sinr.shape == (6, 4, 2)
    assert np.array_equal(sinr[:, 0], report.sinr_bs_sensing)
    assert np.array_equal(sinr[:, 2], report.sinr_uav_sensing[:, :, 1])
    bs = np.asarray(cfg.bs_position_m)
    h = measure(truth.reshape(12, 6), bs).reshape(6, 2, 4)
    draws = np.random.default_rng(2).standard_normal((6, 2, 4))
    # the core today: y = h(zeta_true) + N(0, Psi_true), Psi_true the fused CRB
    crb_true = report.crb_fused.reshape(12, 4)
    today = measure(truth.reshape(12, 6), bs) + draws.reshape(12, 4) * np.sqrt(crb_true)
    p_d = detection_probability(sinr, cfg.p_fa, "perfect")
    for rng in (None, np.random.default_rng(3)):
        det = draw_detections(rng, h, draws, crbs, cfg.weights, p_d)
        assert det.sensor_detected.all() and det.detected.all()
        assert np.array_equal(det.variance, report.crb_fused)  # bit for bit
        assert np.array_equal(det.measurement.reshape(12, 4), today)


def test_fusion_over_the_sensors_that_detected():
    cfg = SystemConfig(n_uavs=2)
    _, _, _, crbs = slot_links(cfg, 4, 1, seed=5)
    w = cfg.weights
    only_bs = np.zeros((4, 3, 1), bool)
    only_bs[:, 0] = True
    variance, seen = detected_fusion(crbs, w, only_bs)
    assert seen.all()
    np.testing.assert_allclose(variance, crbs[:, 0], rtol=1e-12)  # the BS's CRB alone
    two = np.ones((4, 3, 1), bool)
    two[:, 1] = False  # u_1 missed
    variance, _ = detected_fusion(crbs, w, two)
    kept = w[[0, 2]] / w[[0, 2]].sum()
    by_hand = 1.0 / np.einsum("s,bsp->bp", kept, 1.0 / crbs[:, [0, 2], 0])
    np.testing.assert_allclose(variance[:, 0], by_hand, rtol=1e-12)
    none = np.zeros((4, 3, 1), bool)
    det = draw_detections(None, np.zeros((4, 1, 4)), np.ones((4, 1, 4)), crbs, w,
                          none.astype(float))  # fmt: skip
    assert not det.detected.any()
    assert np.isinf(det.variance).all() and np.isnan(det.measurement).all()
    # a sensor outside the fusion (weight 0) that alone detects gives no measurement
    variance, seen = detected_fusion(crbs, np.array([0.0, 0.5, 0.5]), only_bs)
    assert not seen.any() and np.isinf(variance).all()


def test_clutter_counts_are_poisson():
    rate, b, s = 3.0, 20000, 3
    clutter = draw_clutter(BatchSeeds(4, b).spawn(1)[0], b, s, rate, REGION)
    counts = clutter.count.ravel().astype(float)
    n = counts.size
    assert abs(counts.mean() - rate) <= 4 * np.sqrt(rate / n)
    assert abs(counts.var(ddof=1) - rate) <= 4 * np.sqrt((rate + 2 * rate**2) / n)
    p0 = np.exp(-rate)
    assert abs((counts == 0).mean() - p0) <= 4 * np.sqrt(p0 * (1 - p0) / n)
    observed = np.bincount(counts.astype(int), minlength=clutter_cap(rate) + 1)[:8]
    expected = stats.poisson.pmf(np.arange(8), rate) * n
    assert stats.chisquare(observed, expected * observed.sum() / expected.sum()).pvalue > 1e-3
    # padding: the first count entries of each row are real, the rest NaN
    c = clutter.measurement.shape[2]
    assert clutter.measurement.shape == (b, s, c, 4) and c == counts.max()
    assert np.array_equal(clutter.mask, np.arange(c) < clutter.count[..., None])
    assert np.isnan(clutter.measurement[~clutter.mask]).all()


def test_clutter_cap_truncates_only_the_far_tail():
    assert clutter_cap(0.0) == 0
    for rate in (0.1, 5.0, 50.0, 900.0):
        cap = clutter_cap(rate)
        assert stats.poisson.sf(cap, rate) < 1e-12 <= stats.poisson.sf(cap - 1, rate)


def test_clutter_is_uniform_over_the_region():
    b, s = 4000, 3
    clutter = draw_clutter(np.random.default_rng(6), b, s, 2.0, REGION)
    points = clutter.measurement[clutter.mask]  # (about 24000, 4)
    assert points.shape[0] > 20000 and REGION.contains(points).all()
    for axis, (lo, hi) in enumerate(REGION.bounds):
        assert stats.kstest(points[:, axis], stats.uniform(lo, hi - lo).cdf).pvalue > 1e-3
    assert stats.kstest(points[:, 0], stats.uniform(20.0, 400.0).cdf).pvalue < 1e-6  # can fail


def test_no_clutter_draws_nothing_at_rate_zero():
    rng = np.random.default_rng(7)
    before = rng.bit_generator.state
    clutter = draw_clutter(rng, 5, 3, 0.0, REGION)
    assert clutter.measurement.shape == (5, 3, 0, 4) and clutter.count.sum() == 0
    assert rng.bit_generator.state == before


def test_clutter_intensity_integrates_to_the_rate():
    rate = 5.0
    assert REGION.volume == pytest.approx(480.0 * 1.1 * 3.0 * 20.0)
    # midpoints of an 8^4 grid over the region widened by half its width each side: the
    # region is exactly its middle 4^4 cells, and kappa is constant on each cell
    lo, hi = REGION.bounds.T
    width = hi - lo
    edges = [np.linspace(a - w / 2, b + w / 2, 9) for a, b, w in zip(lo, hi, width, strict=True)]
    mids = np.stack(np.meshgrid(*[(e[1:] + e[:-1]) / 2 for e in edges], indexing="ij"), -1)
    kappa = clutter_intensity(mids, rate, REGION)
    assert kappa.sum() * np.prod(2 * width / 8) == pytest.approx(rate, rel=1e-12)
    assert set(np.unique(kappa)) == {0.0, rate / REGION.volume}
    assert clutter_intensity(np.array([600.0, 0.5, 0.0, 0.0]), rate, REGION) == 0.0


def test_seeded_draws_are_reproducible_and_per_environment():
    p = np.full((3, 3, 2), 0.5)

    def slot(seeds):
        rng = BatchSeeds(seeds, len(seeds)).spawn_per_environment()
        hit = draw_detections(rng, *no_measurement(len(seeds), 3, 2), p[: len(seeds)])
        return hit.sensor_detected, draw_clutter(rng, len(seeds), 3, 4.0, REGION)

    hits, clutter = slot([7, 8, 9])
    again_hits, again = slot([7, 8, 9])
    assert np.array_equal(hits, again_hits)
    assert np.array_equal(clutter.measurement, again.measurement, equal_nan=True)
    alone_hits, alone = slot([8])  # environment 8 alone draws what it drew in the batch
    assert np.array_equal(alone_hits[0], hits[1])
    own = alone.measurement[0][alone.mask[0]]
    assert np.array_equal(own, clutter.measurement[1][clutter.mask[1]])
    assert not np.array_equal(hits[0], hits[1])


def test_configuration_keys_and_region():
    cfg = SystemConfig()
    assert (cfg.detection, cfg.p_fa, cfg.clutter_rate) == ("perfect", 1e-4, 0.0)
    region = SurveillanceRegion.of(cfg)
    assert region.bounds.tolist() == [[0, 300], [0, np.pi / 2], [-np.pi, np.pi], [-20, 20]]
    assert region.volume == pytest.approx(300 * np.pi**2 * 40)
    on = build_config(
        overrides={"tracker": "gm-phd", "detection": "swerling1", "clutter_rate": 5, "p_fa": 1e-3}
    )
    assert (on.detection, on.clutter_rate, on.p_fa) == ("swerling1", 5.0, 1e-3)
    for overrides, needle in [
        ({"detection": "swerling3"}, "detection: Input should be 'perfect' or 'swerling1'"),
        ({"p_fa": 1.0}, "p_fa: Input should be less than 1"),
        ({"p_fa": 0.0}, "p_fa: Input should be greater than 0"),
        ({"clutter_rate": -1}, "clutter_rate: Input should be greater than or equal to 0"),
        ({"surveillance_theta_rad": [0, 4]}, "surveillance_theta_rad: needs finite low < high, "
         "both in [0, 3.14159], got [0.0, 4.0]"),
        ({"surveillance_range_m": [50, 50]}, "surveillance_range_m: needs finite low < high"),
        ({"surveillance_radial_velocity_mps": [-np.inf, 1]}, "surveillance_radial_velocity_mps"),
    ]:  # fmt: skip
        with pytest.raises(ConfigError) as err:
            build_config(overrides=overrides)
        assert needle in str(err.value)
