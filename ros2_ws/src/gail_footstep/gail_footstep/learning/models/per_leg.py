"""PerLegActor: one small network shared by the four legs, each reading the terrain ahead of its own foot.

Where a foot should go next depends mostly on the terrain profile in front of that foot (the next
tread's edges) and on where the other feet stand. The CNN actor (encoder.py) must find each foot's
row in the whole 2 x 100 x 10 view and learn that four times over; with a few hundred pairs per
suite it does not. Here, per leg i (LF RF LH RH) the input is
  - the profile under the foot's side of the view: the 2 view columns nearest the nominal foot y
    (left legs +0.246 m, right legs -0.246 m, sim_bridge.robot.model), rows from
    behind_m behind to ahead_m ahead of the foot's x, linearly interpolated at the foot's
    sub-cell position, heights re-referenced to the foot: h - z_base - z_i (channel 0 of the view
    is h - z_base; the feet vector holds z_i = z_foot - z_base), 0 where unknown, plus the known
    mask;
  - the normalised feet vector (8,) and the leg's one-hot (4,);
and one MLP (shared weights) gives the leg's (x, z) in normalised action units, or (actor
"per_leg_bins") the logits of its x bins and its z (models.distributions). Four times the
pairs per weight, and a foot-centred view of the terrain: translation along the stairs does not
have to be learned.

    profile (2 ch x 2 cols x n_rows) + feet_n (8) + one-hot (4) -> Linear hidden -> ELU
        -> Linear hidden -> ELU -> Linear 2
"""

from __future__ import annotations

import torch
from torch import nn

from sim_bridge.robot.kinematics import nominal_foot_positions


class PerLegActor(nn.Module):
    def __init__(self, view: dict, hidden: int = 128, behind_m: float = 0.2, ahead_m: float = 0.7, out_per_leg: int = 2,
                 extra_in: int = 0):
        super().__init__()
        self.x_min_m, self.res = float(view["x_min_m"]), float(view["resolution_m"])
        self.n_x, self.n_y = int(view["n_x"]), int(view["n_y"])
        col_w = int(view["y_pool"]) * self.res
        half_y = 0.5 * self.n_y * col_w
        cols = []
        for y in nominal_foot_positions()[:, 1]:
            # the two columns whose boundary is nearest the nominal foot y
            b = int(round((float(y) + half_y) / col_w))
            cols.append([min(max(b - 1, 0), self.n_y - 1), min(max(b, 0), self.n_y - 1)])
        self.register_buffer("cols", torch.tensor(cols, dtype=torch.long))  # (4, 2)
        self.offsets = torch.arange(-int(round(behind_m / self.res)), int(round(ahead_m / self.res)))  # rows
        n_in = 2 * 2 * len(self.offsets) + 8 + 4 + int(extra_in)
        self.mlp = nn.Sequential(nn.Linear(n_in, hidden), nn.ELU(), nn.Linear(hidden, hidden), nn.ELU(),
                                 nn.Linear(hidden, out_per_leg))
        self.out_per_leg = int(out_per_leg)
        nn.init.uniform_(self.mlp[-1].weight, -1e-3, 1e-3)  # the initial policy: the mean action
        nn.init.zeros_(self.mlp[-1].bias)
        self.register_buffer("one_hot", torch.eye(4))

    def profiles(self, view_map: torch.Tensor, feet: torch.Tensor) -> torch.Tensor:
        """(B, 4, 2, 2, n_rows): per leg, channel (height re the foot, mask), column, row."""
        B = view_map.shape[0]
        x = feet[:, 0::2]  # (B, 4) foot x re the base [m]
        z = feet[:, 1::2]
        f = (x - self.x_min_m) / self.res - 0.5  # fractional view row of the foot
        r0 = torch.floor(f)
        w = (f - r0).unsqueeze(-1)  # (B, 4, 1)
        rows = r0.long().unsqueeze(-1) + self.offsets.to(view_map.device)  # (B, 4, R)
        R = rows.shape[-1]
        # every leg at once (one gather per interpolation row, not four): band[b, leg, ch, row, col]
        band = view_map[:, :, :, self.cols].permute(0, 3, 1, 2, 4)  # (B, 4, 2, n_x, 2)
        hm, m = torch.zeros(()), torch.zeros(())
        for k, wk in ((0, 1.0 - w), (1, w)):  # wk (B, 4, 1)
            r = rows + k  # (B, 4, R)
            inside = ((r >= 0) & (r < self.n_x)).to(view_map.dtype)
            idx = r.clamp(0, self.n_x - 1)
            g = torch.gather(band, 3, idx[:, :, None, :, None].expand(B, 4, 2, R, 2))  # (B, 4, 2, R, 2)
            mk = g[:, :, 1] * inside[..., None] * wk.view(B, 4, 1, 1)  # interpolation weight x known fraction
            hm = hm + mk * g[:, :, 0]
            m = m + mk
        # the known-weighted mean height of the two rows, re-referenced to the foot; 0 where unknown
        known = m > 1e-6
        height = torch.where(known, hm / m.clamp(min=1e-6) - z.view(B, 4, 1, 1), torch.zeros_like(m))
        return torch.stack([height, m], dim=2).permute(0, 1, 2, 4, 3)  # (B, 4, 2 ch, 2 cols, R)

    def forward(self, obs: dict[str, torch.Tensor], feet_normalised: torch.Tensor) -> torch.Tensor:
        """(B, 4 out_per_leg), legs in order: mu (x, z) in normalised action units each (out_per_leg
        2), or the bins' logits then mu_z (FootstepBinsDist)."""
        prof = self.profiles(obs["map"], obs["feet"])  # (B, 4, 2, 2, R)
        B = prof.shape[0]
        legs = torch.cat([prof.reshape(B, 4, -1), feet_normalised[:, None, :].expand(B, 4, -1),
                          self.one_hot[None].expand(B, 4, 4)], dim=-1)
        return self.mlp(legs).reshape(B, 4 * self.out_per_leg)



class PerLegBinsActor(PerLegActor):
    """PerLegActor choosing each leg's x among FootstepBins (models.distributions), one leg after
    the other in the crawl's order, with a score of the terrain at each candidate added to the
    MLP's logits:

        logit_b = g_b(profile, stance, leg, moved) + s(profile around x_foot + dx_b)   (b != keep)
        logit_keep = g_keep(...)

    g is PerLegActor's MLP (n_bins + 1 outputs: the logits and z). Its feet input is the stance
    the leg swings from: the current feet with the legs that swing before it in the crawl already
    at their chosen footholds, and `moved` (4,) says which those are. So the set is decided as the
    crawl executes it, and one hind foot can climb while the other waits (independent legs cannot
    say "exactly one of the two"). s is a small 1-D CNN over the leg's profile rows (the same score
    for the same terrain wherever it lies ahead of the foot: a tread's safe middle looks alike on
    every staircase), linearly interpolated at each bin's dx; keeping the foot is no place on the
    terrain, so it has no s term.

        profile (4 ch: height and mask of 2 columns, R rows) -> conv 5 -> ELU -> conv 5 -> ELU
            -> conv 1 -> s (R,)
    """

    def __init__(self, view: dict, hidden: int = 128, bins=None, behind_m: float = 0.2, ahead_m: float = 0.7,
                 channels: int = 16):
        from gail_footstep.learning.models.distributions import FootstepBins

        bins = bins or FootstepBins()
        super().__init__(view, hidden, behind_m, ahead_m, out_per_leg=bins.n + 1, extra_in=4)
        self.n_bins, self.keep = bins.n, bins.keep_index
        self.local = nn.Sequential(
            nn.Conv1d(4, channels, 5, padding=2),
            nn.ELU(),
            nn.Conv1d(channels, channels, 5, padding=2),
            nn.ELU(),
            nn.Conv1d(channels, 1, 1),
        )
        nn.init.zeros_(self.local[-1].weight)  # the initial policy: the MLP's (uniform) logits
        nn.init.zeros_(self.local[-1].bias)
        # each bin's fractional profile row: the profile's row k lies (offsets[0] + k) res from the foot
        k = (bins.centres() / self.res - float(self.offsets[0])).clamp(0, len(self.offsets) - 1)
        k0 = torch.floor(k).long().clamp(max=len(self.offsets) - 2)
        self.register_buffer("k0", k0)
        self.register_buffer("kw", k - k0.float())
        self.register_buffer("not_keep", (torch.arange(bins.n) != bins.keep_index).float())

    def terrain(self, obs: dict[str, torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
        """(profiles flattened (B, 4, P), the terrain score at each bin (B, 4, n)): what a set's
        legs share, computed once per state."""
        prof = self.profiles(obs["map"], obs["feet"])  # (B, 4, 2, 2, R)
        B, R = prof.shape[0], prof.shape[-1]
        s = self.local(prof.reshape(B * 4, 4, R)).reshape(B, 4, R)
        at = s[..., self.k0] * (1.0 - self.kw) + s[..., self.k0 + 1] * self.kw
        return prof.reshape(B, 4, -1), at

    def head(
        self, terrain: tuple[torch.Tensor, torch.Tensor], stance_n: torch.Tensor, moved: torch.Tensor
    ) -> torch.Tensor:
        """(B, 4, n_bins + 1): per leg the bins' logits, then mu_z in normalised units, from
        terrain(obs), each leg's normalised stance feet (B, 4, 8) and moved (B, 4, 4)."""
        prof, at = terrain
        B = prof.shape[0]
        g = self.mlp(torch.cat([prof, stance_n, self.one_hot[None].expand(B, 4, 4), moved], dim=-1))
        return torch.cat([g[..., :self.n_bins] + at * self.not_keep, g[..., self.n_bins:]], dim=-1)
