"""The policy's action distributions over normalised actions u = (a - mean_a) / std_a.

Both have one interface, which PPO, the GAIL runner and the safety layer use:
    sample(generator) -> u (B, A);  mode() -> u (B, A);  log_prob(u) -> (B,);  entropy() -> (B,);
    params() -> (B, P), the numbers that define it (stored with a rollout);
    kl_from(old_params) -> KL(old || self) (B,).

GaussianDist: N(mu, diag(sigma^2)), the report's continuous action.

FootstepBinsDist (footstep mode, 8-D actions (x, z) per leg): per leg an independent categorical
over the x displacements of FootstepBins (1 cm apart; the bin at 0 keeps the foot) and a Gaussian
over z. Where the expert keeps a foot in one state and steps it 0.3 m in a nearly equal one, a
Gaussian mean lands between the two, on the riser; the categorical puts its mass on the two
modes, and its mode is one of them. log p(u) = sum_legs [log softmax(l)_b(x) + log N(z; mu_z,
sigma_z)], with b(x) the bin nearest the action's x. Its most likely action (mode) decides keep or
step first (p(keep) against 1 - p(keep)), then where.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch.distributions import Normal


@dataclass(frozen=True)
class FootstepBins:
    """The x displacements a per-leg categorical chooses from: dx_min_m, dx_min_m + step_m, ...,
    dx_max_m. The expert's candidates lie on this grid (1 cm from the foot's x, at most
    back_step_m behind and max_foot_step_m ahead)."""

    dx_min_m: float = -0.04
    """Least displacement (a step back) [m]."""
    dx_max_m: float = 0.44
    """Largest displacement [m]."""
    step_m: float = 0.01
    """Grid spacing [m]."""

    def __post_init__(self) -> None:
        if not (self.step_m > 0.0 and self.dx_min_m <= 0.0 <= self.dx_max_m):
            raise ValueError("FootstepBins: need step_m > 0 and dx_min_m <= 0 <= dx_max_m")

    @property
    def n(self) -> int:
        return int(round((self.dx_max_m - self.dx_min_m) / self.step_m)) + 1

    @property
    def keep_index(self) -> int:
        """The bin of dx = 0 (the foot stays)."""
        return int(round(-self.dx_min_m / self.step_m))

    def centres(self) -> torch.Tensor:
        """(n,) the bins' displacements [m]."""
        return self.dx_min_m + self.step_m * torch.arange(self.n, dtype=torch.float32)

    def index(self, dx_m: torch.Tensor) -> torch.Tensor:
        """The bin nearest each displacement (clamped to the grid), long."""
        return torch.round((dx_m - self.dx_min_m) / self.step_m).clamp(0, self.n - 1).long()

    def to_dict(self) -> dict:
        return asdict(self)


def gaussian_kl(mu0, sigma0, mu1, sigma1) -> torch.Tensor:
    """KL(N0 || N1) per row, diagonal Gaussians:
    sum_i log(s1/s0) + (s0^2 + (m0 - m1)^2) / (2 s1^2) - 1/2."""
    return torch.sum(torch.log(sigma1 / sigma0) + (sigma0**2 + (mu0 - mu1) ** 2) / (2.0 * sigma1**2) - 0.5, dim=-1)


class GaussianDist:
    """N(mu, diag(sigma^2)) in normalised units."""

    def __init__(self, mu: torch.Tensor, sigma: torch.Tensor):
        self.normal = Normal(mu, sigma)

    def sample(self, generator: torch.Generator | None = None) -> torch.Tensor:
        n = self.normal
        return n.mean + n.stddev * torch.randn(n.mean.shape, generator=generator)

    def mode(self) -> torch.Tensor:
        return self.normal.mean

    def log_prob(self, u: torch.Tensor) -> torch.Tensor:
        return self.normal.log_prob(u).sum(-1)

    def entropy(self) -> torch.Tensor:
        return self.normal.entropy().sum(-1)

    def params(self) -> torch.Tensor:
        return torch.cat([self.normal.mean, self.normal.stddev], dim=-1)

    def kl_from(self, old_params: torch.Tensor) -> torch.Tensor:
        """KL(N_old || N_self) (gaussian_kl)."""
        A = self.normal.mean.shape[-1]
        return gaussian_kl(old_params[..., :A], old_params[..., A:], self.normal.mean, self.normal.stddev)


class FootstepBinsDist:
    """Per-leg categorical x and Gaussian z (module doc). logits (B, 4, n) over bins.centres();
    mu_z_u (B, 4) and sigma_z_u (B, 4) in normalised units; act_mean, act_std (8,) the action
    normaliser (x, z per leg)."""

    def __init__(self, logits: torch.Tensor, mu_z_u: torch.Tensor, sigma_z_u: torch.Tensor, bins: FootstepBins,
                 act_mean: torch.Tensor, act_std: torch.Tensor):
        self.logits = logits - torch.logsumexp(logits, dim=-1, keepdim=True)  # log p per bin
        self.z = Normal(mu_z_u, sigma_z_u)
        self.bins = bins
        self.centres = bins.centres().to(logits.dtype)
        self.mean_x, self.std_x = act_mean[0::2], act_std[0::2]
        self.mean_z, self.std_z = act_mean[1::2], act_std[1::2]

    def _u_from(self, idx: torch.Tensor, z_u: torch.Tensor) -> torch.Tensor:
        x_u = (self.centres[idx] - self.mean_x) / self.std_x  # (B, 4)
        return torch.stack([x_u, z_u], dim=-1).reshape(idx.shape[0], 8)

    def bin_of(self, u: torch.Tensor) -> torch.Tensor:
        """(B, 4) the bin of each leg's x in actions u (B, 8)."""
        x = u.reshape(-1, 4, 2)[..., 0] * self.std_x + self.mean_x
        return self.bins.index(x)

    def sample(self, generator: torch.Generator | None = None) -> torch.Tensor:
        B = self.logits.shape[0]
        p = self.logits.exp().reshape(B * 4, -1)
        idx = torch.multinomial(p, 1, generator=generator).reshape(B, 4)
        z_u = self.z.mean + self.z.stddev * torch.randn(self.z.mean.shape, generator=generator)
        return self._u_from(idx, z_u)

    def mode(self) -> torch.Tensor:
        """The most likely action: per leg, keep the foot when p(keep) >= 1/2, else the step bin
        where the step probability, smoothed over the neighbouring bins (1/4, 1/2, 1/4), is
        largest. Keeping is one bin while a step's probability spreads over several (the label's
        own spread and the model's): a plain argmax over the bins keeps a foot that is more
        likely to step than not."""
        p = self.logits.exp()
        k = self.bins.keep_index
        step = p.clone()
        step[..., k] = 0.0
        smooth = 0.5 * step
        smooth[..., 1:] += 0.25 * step[..., :-1]
        smooth[..., :-1] += 0.25 * step[..., 1:]
        smooth[..., k] = -1.0
        idx = torch.where(p[..., k] >= 0.5, torch.full_like(p[..., k], k, dtype=torch.long), smooth.argmax(dim=-1))
        return self._u_from(idx, self.z.mean)

    def log_prob(self, u: torch.Tensor) -> torch.Tensor:
        idx = self.bin_of(u)
        lp_x = torch.gather(self.logits, -1, idx.unsqueeze(-1)).squeeze(-1)  # (B, 4)
        lp_z = self.z.log_prob(u.reshape(-1, 4, 2)[..., 1])
        return (lp_x + lp_z).sum(-1)

    def entropy(self) -> torch.Tensor:
        h_x = -(self.logits.exp() * self.logits).sum(-1)  # (B, 4)
        return (h_x + self.z.entropy()).sum(-1)

    def params(self) -> torch.Tensor:
        B = self.logits.shape[0]
        return torch.cat([self.logits.reshape(B, -1), self.z.mean, self.z.stddev], dim=-1)

    def kl_from(self, old_params: torch.Tensor) -> torch.Tensor:
        """KL(old || self): sum_legs [sum_b p0 (log p0 - log p1) + the Gaussian z term]."""
        B, n = self.logits.shape[0], self.logits.shape[-1]
        l0 = old_params[:, :4 * n].reshape(B, 4, n)
        m0, s0 = old_params[:, 4 * n:4 * n + 4], old_params[:, 4 * n + 4:]
        kl_x = (l0.exp() * (l0 - self.logits)).sum(-1)
        return kl_x.sum(-1) + gaussian_kl(m0, s0, self.z.mean, self.z.stddev)


def soft_bin_targets(dx_m: torch.Tensor, bins: FootstepBins, sigma_bins: float = 1.0) -> torch.Tensor:
    """Training targets (B, 4, n) for the expert's displacements dx_m (B, 4): a kept foot
    (|dx| < step/2) is one-hot on the keep bin; a step is a Gaussian over the other bins, centred
    on its bin with sigma_bins bins of spread (a foothold 1 cm off costs less than one 10 cm off;
    the keep bin gets none of it: keeping is not a short step)."""
    n, k = bins.n, bins.keep_index
    idx = bins.index(dx_m)  # (B, 4)
    j = torch.arange(n, dtype=torch.float32)
    w = torch.exp(-0.5 * ((j - idx.unsqueeze(-1).float()) / max(sigma_bins, 1e-6)) ** 2)
    w[..., k] = 0.0
    w = w / w.sum(-1, keepdim=True).clamp_min(1e-12)
    keep = (dx_m.abs() < 0.5 * bins.step_m).unsqueeze(-1)
    one_hot = torch.zeros_like(w)
    one_hot[..., k] = 1.0
    return torch.where(keep, one_hot, w)



class SequentialBinsDist:
    """The per_leg_bins policy: FootstepBinsDist's per-leg categorical x and Gaussian z, each leg
    conditioned on the legs that swing before it in the crawl (ActorCritic.bins_out):

        pi(a | s) = prod_{j in crawl order} pi_j(a_j | s, a_<j).

    sample() and mode() decide leg after leg (four passes of the head over one terrain pass);
    log_prob(u) is one teacher-forced pass. entropy(), params() and kl_from() are those of the
    conditionals along the actions of the last log_prob(), or else of the last sample() or mode()
    (the rollout's actions, as PPO evaluates an autoregressive policy)."""

    def __init__(self, ac, obs: dict):
        self.ac, self.obs = ac, obs
        self.bins = ac.bins
        self.terrain = ac.actor_enc.terrain(obs)
        self.B = obs["feet"].shape[0]
        self.cond: FootstepBinsDist | None = None

    def _dist(self, per_leg: torch.Tensor) -> FootstepBinsDist:
        sigma_z = self.ac.log_std[1::2].exp().expand(per_leg.shape[0], -1)
        return FootstepBinsDist(per_leg[..., :-1], per_leg[..., -1], sigma_z, self.bins, self.ac.act_norm.mean,
                                self.ac.act_norm.std)

    def _decide(self, pick) -> torch.Tensor:
        """Leg after leg in crawl order: pick(FootstepBinsDist of the legs' conditionals) -> u
        (B, 8); keeps each leg's conditional for params()."""
        act_m = torch.zeros(self.B, 8)
        decided = torch.zeros(self.B, 4)
        u = torch.zeros(self.B, 8)
        rows = torch.zeros(self.B, 4, self.bins.n + 1)
        for j in self.ac.crawl_order:
            per_leg = self.ac.bins_out(self.obs, act_m, decided, self.terrain)
            rows[:, j] = per_leg[:, j]
            uj = pick(self._dist(per_leg))
            u[:, 2 * j:2 * j + 2] = uj[:, 2 * j:2 * j + 2]
            act_m = self.ac.act_norm.inverse(u) * torch.repeat_interleave(decided + torch.eye(4)[j], 2, dim=-1)
            decided = decided.clone()
            decided[:, j] = 1.0
        self.cond = self._dist(rows)
        return u

    def sample(self, generator: torch.Generator | None = None) -> torch.Tensor:
        return self._decide(lambda d: d.sample(generator))

    def mode(self) -> torch.Tensor:
        return self._decide(lambda d: d.mode())

    def log_prob(self, u: torch.Tensor) -> torch.Tensor:
        act_m = self.ac.act_norm.inverse(u)
        self.cond = self._dist(self.ac.bins_out(self.obs, act_m, torch.ones(self.B, 4), self.terrain))
        return self.cond.log_prob(u)

    def _need(self) -> FootstepBinsDist:
        if self.cond is None:
            self.mode()
        return self.cond

    def entropy(self) -> torch.Tensor:
        return self._need().entropy()

    def params(self) -> torch.Tensor:
        return self._need().params()

    def kl_from(self, old_params: torch.Tensor) -> torch.Tensor:
        return self._need().kl_from(old_params)
