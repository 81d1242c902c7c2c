"""HAPPO pieces on toy batches: the sequential M factor, the clipped surrogate, GAE."""

import torch

from swarm_isac.config import TrainingConfig
from swarm_isac.marl.happo import clipped_surrogate, gae, sequential_actor_updates
from swarm_isac.policies.actor import Actor


def test_clipped_surrogate_matches_hand_computation():
    logp_old = torch.zeros(4)
    # ratios 1.5, 0.5, 1.1, 0.9 ; eps = 0.2
    logp_new = torch.log(torch.tensor([1.5, 0.5, 1.1, 0.9]))
    m = torch.tensor([2.0, 2.0, -1.0, -3.0])
    loss, ratio = clipped_surrogate(logp_new, logp_old, m, 0.2)
    # min(r M, clip(r) M): 1.5*2 vs 1.2*2 -> 2.4; 0.5*2 vs 0.8*2 -> 1.0;
    # 1.1*-1 vs 1.1*-1 -> -1.1; 0.9*-3 vs 0.9*-3 -> -2.7
    expected = -(2.4 + 1.0 - 1.1 - 2.7) / 4
    assert torch.allclose(loss, torch.tensor(expected))
    assert torch.allclose(ratio, torch.tensor([1.5, 0.5, 1.1, 0.9]))


def test_happo_factor_is_product_of_earlier_ratios():
    torch.manual_seed(0)
    cfg = TrainingConfig(hidden_sizes=[8], lr=3e-2, ppo_epochs=3, num_minibatches=2)
    n_agents, samples = 3, 64
    actors = [Actor(4, 2, cfg.hidden_sizes, 0.0) for _ in range(n_agents)]
    opts = [torch.optim.Adam(a.parameters(), lr=cfg.lr) for a in actors]
    obs = [torch.randn(samples, 4) for _ in range(n_agents)]
    with torch.no_grad():
        acts = [a.dist(o).sample() for a, o in zip(actors, obs, strict=True)]
        logp_old = [a.log_prob(o, x) for a, o, x in zip(actors, obs, acts, strict=True)]
    adv = torch.randn(samples)
    order = [2, 0, 1]
    used, _ = sequential_actor_updates(
        actors, opts, obs, acts, logp_old, adv, order, cfg, torch.Generator().manual_seed(1)
    )
    with torch.no_grad():
        ratios = {
            i: (actors[i].log_prob(obs[i], acts[i]) - logp_old[i]).exp() for i in range(n_agents)
        }
    assert torch.equal(used[0], torch.ones(samples))
    assert torch.allclose(used[1], ratios[2])
    assert torch.allclose(used[2], ratios[2] * ratios[0])
    assert not torch.allclose(ratios[2], torch.ones(samples))  # the agents did move


def test_gae_lambda_one_gives_discounted_returns():
    rewards = torch.tensor([[1.0], [2.0], [3.0]])
    values = torch.tensor([[0.5], [0.1], [-1.0]])
    adv, ret = gae(rewards, values, gamma=0.9, lam=1.0)
    expected = torch.tensor([[1 + 0.9 * 2 + 0.81 * 3], [2 + 0.9 * 3], [3.0]])
    assert torch.allclose(ret, expected)
    assert torch.allclose(adv, expected - values)
