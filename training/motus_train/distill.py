"""Distillation targets for `train --distill TEACHER` (guidance, gd2 and gd3) and `--step-distill N`
(the sampler's steps, sd8), and the teacher they are built from."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from .config import MotusConfig
from .diffusion import Schedule, guided, respaced_timesteps
from .model import MMoFusion


@dataclass
class Distill:
    """Guidance distillation (Meng et al., CVPR 2023, stage one): the student learns, in one pass,
    the teacher's guided x0 = ∅ + ω (cond − ∅), so the runtime can sample at ω = 1 and skip the
    unconditional half of every step. The ∅ pass is built as the runtime builds it (style dropped;
    with uncond "speech" the speech as well). Where a window's own conditioning already drops
    both, cond equals ∅ and the target is the teacher's plain output, so the student's ∅ pass
    stays the teacher's and further guidance on top of it still means what it did."""
    teacher: torch.nn.Module
    guidance: float
    uncond: str

    def sample_t(self, n: int, gen: torch.Generator | None, steps: int) -> torch.Tensor:
        return torch.randint(0, steps, (n,), generator=gen)

    @torch.no_grad()
    def target(self, x_t, t, b: dict) -> torch.Tensor:
        return guided(self.teacher, b["audio"], b["emotion"], b["identity"], self.guidance, known=b["x0"],
                      known_mask=b["known_mask"], uncond=self.uncond, visible=b["visible"],
                      style_keep=b["keep"], audio_present=b["audio_present"])(x_t, t)


@dataclass
class StepDistill(Distill):
    """Progressive distillation of the sampler (Salimans & Ho, ICLR 2022). The student samples DDIM
    on an N-step grid, respaced as the runtime respaces (respaced_timesteps), and learns at each grid
    step τ the x0 whose one DDIM step to the next grid step τ' lands where two of the teacher's
    land (τ → the midpoint → τ', each pass the teacher's guided x0 as in Distill). N forwards then
    do what 2N did; each round halves again (8 → 4 → 2 → 1). `substeps` K > 2 has the teacher take
    K steps per student step (N forwards doing what KN did, in one round, at K teacher passes per
    training step). Known frames are clamped between the teacher's steps as the runtime clamps
    them at every step. Training states come from forward-noised capture at the grid's steps, as
    in the paper: no sampling chains are run."""
    steps: int = 4
    substeps: int = 2   # teacher steps per student step: 2 in the paper; more reaches a finer teacher in one round
    alphas_cumprod: np.ndarray | None = None
    col_part: np.ndarray | None = None

    def __post_init__(self):
        self.grid = torch.tensor(respaced_timesteps(len(self.alphas_cumprod), self.steps))
        self.ac = torch.as_tensor(self.alphas_cumprod, dtype=torch.float64)

    def sample_t(self, n: int, gen: torch.Generator | None, steps: int) -> torch.Tensor:
        return self.grid[torch.randint(0, len(self.grid), (n,), generator=gen)]

    def _ab(self, t: torch.Tensor) -> torch.Tensor:
        # ᾱ at t in float64 (the coefficients near t = 0 divide by 1 − ᾱ), 1 where t < 0 (after the last step)
        return torch.where(t >= 0, self.ac[t.clamp(min=0)], torch.ones((), dtype=torch.float64))

    @staticmethod
    def _bcast(c: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
        return c.to(like).view(-1, *([1] * (like.dim() - 1)))

    def ddim(self, x, x0, ab, ab_next):
        """DDIM (η = 0) from level ab to ab_next: x' = c_x x + c_0 x0."""
        c_x = ((1 - ab_next) / (1 - ab)).sqrt()
        return self._bcast(c_x, x) * x + self._bcast(ab_next.sqrt() - c_x * ab.sqrt(), x) * x0

    @torch.no_grad()
    def target(self, x_t, t, b: dict) -> torch.Tensor:
        tc = t.cpu()
        i = torch.searchsorted(self.grid, tc)
        nxt = torch.where(i > 0, self.grid[(i - 1).clamp(min=0)], torch.full_like(tc, -1))
        k = self.substeps
        cols = (None if self.col_part is None else    # known entries, as the runtime clamps them each step
                b["known_mask"][..., torch.as_tensor(self.col_part, device=x_t.device)])
        x, at = x_t, tc
        for j in range(1, k + 1):   # the teacher's k DDIM steps from τ to τ', evenly spread
            to = nxt if j == k else torch.div((k - j) * tc + j * nxt.clamp(min=0), k, rounding_mode="floor")
            ab, ab_to = self._ab(at), self._ab(to)
            x = self.ddim(x, super().target(x, at.to(t.device), b), ab, ab_to)
            if j < k and cols is not None:
                fresh = (self._bcast(ab_to.sqrt(), x_t) * b["x0"]
                         + self._bcast((1 - ab_to).sqrt(), x_t) * torch.randn_like(x_t))
                x = cols * fresh + (1 - cols) * x
            at = to
        # the x0 whose one DDIM step takes x_t to the teacher's x at τ': x = c_x x_t + c_0 x0
        ab, ab_next = self._ab(tc), self._ab(nxt)
        c_x = ((1 - ab_next) / (1 - ab)).sqrt()
        c_0 = ab_next.sqrt() - c_x * ab.sqrt()
        return (x - self._bcast(c_x, x_t) * x_t) / self._bcast(c_0, x_t)


def spec_from(ap, args, ckpt) -> dict:
    """What to distil: the checkpoint's on --resume, else the flags' (empty: no distillation)."""
    spec = dict(ckpt.get("info", {}).get("distill", {})) if args.resume and ckpt is not None else {}
    if args.distill:
        spec = {"teacher": args.distill}
    if args.distill_guidance is not None:
        spec["guidance"] = args.distill_guidance
    if args.step_distill is not None:
        if not spec:
            ap.error("--step-distill needs --distill TEACHER (the model whose K x N steps the student learns)")
        if not 1 <= args.step_distill <= 500:
            ap.error(f"--step-distill {args.step_distill}: expected 1 to 500 student steps")
        if not 2 <= args.step_distill_substeps <= 16:
            ap.error(f"--step-distill-substeps {args.step_distill_substeps}: expected 2 to 16")
        spec["steps"], spec["substeps"] = args.step_distill, args.step_distill_substeps
    return spec


def setup(ap, spec: dict, phase: str, cfg, device, rank: int):
    """The Distill (or StepDistill) target of `spec`, and the teacher's statistics, which the student
    trains in; sets the student's sampler defaults in cfg (ω 1, and on a step grid its N steps)."""
    from .train import load_init
    if phase != "finetune":
        ap.error("--distill distils a speech-driven model: it needs --phase finetune")
    try:
        tck = load_init(spec["teacher"])
    except (OSError, RuntimeError, ValueError) as e:
        ap.error(f"--distill {spec['teacher']}: cannot read the teacher ({e})")
    tcfg = MotusConfig.from_dict(tck["config"])
    if (tcfg.rep_dim, tcfg.audio_dim) != (cfg.rep_dim, cfg.audio_dim):
        ap.error(f"--distill {spec['teacher']}: teacher's rep/audio widths {tcfg.rep_dim}/{tcfg.audio_dim} "
                 f"differ from the student's {cfg.rep_dim}/{cfg.audio_dim}")
    spec.setdefault("guidance", tcfg.guidance)
    spec["uncond"] = tcfg.uncond
    if "steps" in spec and not 1.0 <= spec["guidance"] <= 20.0:
        ap.error(f"--distill-guidance {spec['guidance']}: expected 1 to 20")
    if "steps" not in spec and not 1.0 < spec["guidance"] <= 20.0:
        ap.error(f"--distill-guidance {spec['guidance']}: expected above 1 (1 needs no distilling) up to 20")
    teacher = MMoFusion(tcfg)
    teacher.load_state_dict(tck.get("ema", tck["model"]))
    teacher.eval().to(device)
    for p_ in teacher.parameters():
        p_.requires_grad_(False)
    if "steps" in spec:
        distill = StepDistill(teacher, float(spec["guidance"]), spec["uncond"], steps=int(spec["steps"]),
                              substeps=int(spec.get("substeps", 2)),
                              alphas_cumprod=Schedule.cosine(cfg.diffusion_steps, cfg.cosine_s).alphas_cumprod,
                              col_part=np.asarray(cfg.column_part))
        cfg.offline_steps = cfg.live_steps = int(spec["steps"])   # the student is trained on that grid only
    else:
        distill = Distill(teacher, float(spec["guidance"]), spec["uncond"])
    # The targets are in the teacher's normalised units, and the student runs unguided.
    cfg.guidance, cfg.live_guidance, cfg.uncond = 1.0, -1.0, tcfg.uncond
    if rank == 0:
        what = (f"{spec.get('substeps', 2) * spec['steps']} steps into {spec['steps']}, " if "steps" in spec
                else "")
        print(f"distilling {spec['teacher']}: {what}guidance {spec['guidance']} (uncond {spec['uncond']})",
              flush=True)
    return distill, tck["stats"]
