import numpy as np
import pytest

from swarm_isac.config import SystemConfig
from swarm_isac.isac import Fading, evaluate_links, fused_crb, sensing_crb, steering_vector


def orthogonal_geometry():
    """One UAV and the target at direction cosines whose steering vectors are orthogonal
    (psi differs by 2/Mx, phi equal), so matched beams do not leak into each other."""
    d_t, d_u = 90.0, 60.0
    psi_t, psi_u, phi = 0.1, 0.1 + 2.0 / 8.0, 0.05

    def point(d, psi):
        return d * np.array([psi, phi, np.sqrt(1 - psi**2 - phi**2)])

    return point(d_t, psi_t), point(d_u, psi_u)


def test_closed_form_sinrs_one_uav_orthogonal_beams():
    cfg = SystemConfig(n_uavs=1, uav_start_positions_m=[(30, 0, 70)])
    target, uav = orthogonal_geometry()
    bs = np.zeros(3)
    a_t = steering_vector(target[None], bs, 8, 8)[0]
    a_u = steering_vector(uav[None], bs, 8, 8)[0]
    assert abs(np.vdot(a_t, a_u)) < 1e-9
    p1, p0 = 1.0, 4.0
    beams = np.stack([np.sqrt(p1 / 64) * a_u, np.sqrt(p0 / 64) * a_t], axis=1)[None]
    rep = evaluate_links(
        cfg, uav[None, None], target[None, None], beams, Fading.draw(None, 1, 1, 1)
    )

    los = 10.0 / 11.0  # K/(K+1), fading off
    d_bt, d_bu, d_ut = np.linalg.norm(target), np.linalg.norm(uav), np.linalg.norm(uav - target)
    g_bs = los * 1e-5 / d_bt**4
    g_un = los * 1e-5 / (d_bt**2 * d_ut**2)
    g_c = los * 1e-5 / d_bu**2
    a0sq = 0.9**2
    sinr_bs = a0sq * g_bs * p0 * 64 / (1e-10 + 1e-11)
    sinr_uav = a0sq * g_un * p0 * 64 / (1e-10 + 1e-11)
    sinr_c = g_c * p1 * 64 / (a0sq * g_un * p0 * 64 + 1e-11)
    assert rep.sinr_bs_sensing[0, 0] == pytest.approx(sinr_bs, rel=1e-9)
    assert rep.sinr_uav_sensing[0, 0, 0] == pytest.approx(sinr_uav, rel=1e-9)
    assert rep.sinr_comm[0, 0] == pytest.approx(sinr_c, rel=1e-9)
    crb_bs = np.array([1 / 1e8, 1e-6, 1e-6, 1e-6]) / sinr_bs**2
    crb_u = np.array([1 / 1e8, 1e-6, 1e-6, 1e-6]) / sinr_uav**2
    np.testing.assert_allclose(rep.crb_fused[0, 0], 1 / (0.5 / crb_bs + 0.5 / crb_u), rtol=1e-9)


def test_target_leakage_option_adds_target_beam_interference():
    cfg = SystemConfig()
    rng = np.random.default_rng(3)
    uav = cfg.uav_positions0[None]
    target = np.array([[[60.0, 0.0, 60.0]]])
    beams = rng.standard_normal((1, 64, 3)) + 1j * rng.standard_normal((1, 64, 3))
    beams *= np.sqrt(5.0) / np.linalg.norm(beams)
    fading = Fading.draw(None, 1, 2, 1)
    base = evaluate_links(cfg, uav, target, beams, fading).sinr_comm
    leaky = cfg.model_copy(update={"comm_count_target_leakage": True})
    assert np.all(evaluate_links(leaky, uav, target, beams, fading).sinr_comm < base)


def test_batched_equals_per_env(cfg, rng):
    b = 6
    uav = cfg.uav_positions0 + rng.uniform(-5, 5, (b, 2, 3))
    target = np.array([60.0, 0.0, 60.0]) + rng.uniform(-5, 5, (b, 1, 3))
    beams = rng.standard_normal((b, 64, 3)) + 1j * rng.standard_normal((b, 64, 3))
    fading = Fading.draw(rng, b, 2, 1)
    batched = evaluate_links(cfg, uav, target, beams, fading)
    for i in range(b):
        one = Fading(
            fading.bs[i : i + 1],
            fading.uav[i : i + 1],
            fading.comm[i : i + 1],
            fading.echo[i : i + 1],
        )
        single = evaluate_links(cfg, uav[i : i + 1], target[i : i + 1], beams[i : i + 1], one)
        for name in ("sinr_bs_sensing", "sinr_uav_sensing", "sinr_comm", "crb_fused"):
            np.testing.assert_allclose(getattr(batched, name)[i], getattr(single, name)[0])


def test_fading_changes_the_channel_but_los_is_deterministic(cfg, rng):
    uav, target = cfg.uav_positions0[None], np.array([[[60.0, 0.0, 60.0]]])
    beams = np.ones((1, 64, 3), complex) * np.sqrt(5.0 / 192)
    los = [
        evaluate_links(cfg, uav, target, beams, Fading.draw(None, 1, 2, 1)).sinr_comm
        for _ in range(2)
    ]
    faded = evaluate_links(cfg, uav, target, beams, Fading.draw(rng, 1, 2, 1)).sinr_comm
    np.testing.assert_array_equal(los[0], los[1])
    assert not np.allclose(faded, los[0])


def test_crb_textbook_power_option():
    sinr = np.array([2.0])
    kappas = np.array([1.0, 1e-6, 1e-6, 1e-6])
    np.testing.assert_allclose(
        sensing_crb(sinr, kappas, 1e8, 1.0)[0], [1 / (2 * 1e8), 5e-7, 5e-7, 5e-7]
    )
    np.testing.assert_allclose(
        sensing_crb(sinr, kappas, 1e8)[0], [1 / (4 * 1e8), 2.5e-7, 2.5e-7, 2.5e-7]
    )


@pytest.mark.parametrize("which", [0, 1, 2])
def test_ci_fusion_all_weight_on_one_receiver(which, rng):
    crbs = rng.uniform(1e-9, 1e-6, (4, 3, 4))
    weights = np.zeros(3)
    weights[which] = 1.0
    np.testing.assert_allclose(fused_crb(crbs, weights), crbs[:, which])


def test_ci_fusion_equal_weights_is_harmonic_mean(rng):
    crbs = rng.uniform(1e-9, 1e-6, (4, 3, 4))
    np.testing.assert_allclose(fused_crb(crbs, np.full(3, 1 / 3)), 3 / (1 / crbs).sum(axis=1))


def test_shared_uav_links_give_the_same_report_at_every_target(cfg, rng):
    from swarm_isac.isac import uav_links

    b = 4
    uav = rng.uniform([-50, -50, 20], [50, 50, 80], (b, 2, 3))
    beams = rng.standard_normal((b, 64, 3)) + 1j * rng.standard_normal((b, 64, 3))
    fading = Fading.draw(rng, b, 2, 1)
    shared = uav_links(cfg, uav, fading)
    for target in rng.uniform([-80, -80, 40], [80, 80, 120], (3, b, 1, 3)):
        alone = evaluate_links(cfg, uav, target, beams, fading)
        reused = evaluate_links(cfg, uav, target, beams, fading, shared)
        for name in ("sinr_bs_sensing", "sinr_uav_sensing", "sinr_comm", "crb_fused"):
            np.testing.assert_array_equal(getattr(reused, name), getattr(alone, name))
