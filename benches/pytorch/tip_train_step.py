"""PyTorch 2.x CPU reference for tipsim's TIP training step, for the speed comparison in
benches/results/speed.md (not part of the test suite).

The same model as predictor/src/model.rs (paper sizes: H = 32, T_p = 11, T_f = 80, K = 6,
planning task with three plans, dropout 0.1), the same loss (winner-takes-all L_acc plus
alpha = 20 times L_task with the planning utility u_P = path length + 5 min(3.64, sum_k w_k
min_t ||plan_t - x_t^(k)||)) and Adam at lr 1e-3. Inputs are random crossings of the right
shapes; only the time per step matters here.

    python3 benches/pytorch/tip_train_step.py --batch 96 --threads 2
    python3 benches/pytorch/tip_train_step.py --batch 32 --threads 1
    python3 benches/pytorch/tip_train_step.py --forward-only --batch 1 --threads 1  # inference

Prints the mean wall time per step (ms), examples per second, and the process CPU time per
step (all threads) over `--steps` timed steps after `--warmup` steps, best of `--repeats` runs.
"""

import argparse

import torch
from torch import nn

from timing import timed

H, TP, TF, K, P = 32, 11, 80, 6, 3
ALPHA, BETA, D_SAFE, EPS = 20.0, 5.0, 3.64, 1e-12


class Tip(nn.Module):
    def __init__(self):
        super().__init__()
        self.embed = nn.Linear(2, H)
        self.lstm = nn.LSTM(H, H, batch_first=True)
        self.task = nn.Linear(2 * TF, H)
        self.hidden = nn.Linear(3 * H, H)
        self.traj = nn.Linear(H, K * TF * 2)
        self.logits = nn.Linear(H, K)
        self.drop = nn.Dropout(0.1)

    def forward(self, obs_xy, obs_valid, plans):
        b = obs_xy.shape[0]
        e = self.drop(torch.relu(self.embed(obs_xy.reshape(2 * b, TP, 2))))
        e = e * obs_valid.reshape(2 * b, TP, 1)
        _, (h, _) = self.lstm(e)
        hs = h[0].reshape(b, 1, 2 * H).expand(b, P, 2 * H)
        v = self.drop(torch.relu(self.task(plans.reshape(b, P, 2 * TF))))
        d = torch.relu(self.hidden(torch.cat([hs, v], 2)))
        return self.traj(d).reshape(b, P, K, TF, 2), self.logits(d)


def norm(d):
    return torch.sqrt((d * d).sum(-1) + EPS)


def loss(offsets, logits, plans, plan_start, truths, optimal):
    b = offsets.shape[0]
    log_w = torch.log_softmax(logits, -1)
    ade = norm(offsets - truths.unsqueeze(2)).mean(-1)  # [B, P, K]
    best = ade.detach().argmin(-1, keepdim=True)
    acc = (ade.gather(-1, best) - log_w.gather(-1, best)).mean()
    w = log_w.exp()
    closest = norm(offsets - plans.unsqueeze(2)).min(-1).values  # [B, P, K]
    safety = torch.clamp((closest * w).sum(-1), max=D_SAFE)
    path = torch.cat([plan_start.reshape(b, 1, 1, 2).expand(b, P, 1, 2), plans], 2)
    efficiency = norm(path[:, :, 1:] - path[:, :, :-1]).sum(-1)
    u = efficiency + BETA * safety
    task = -torch.softmax(u, -1).gather(-1, optimal.unsqueeze(1)).mean()
    return acc + ALPHA * task


def batch(b, gen):
    t_obs = torch.arange(-TP + 1, 1, dtype=torch.float32) * 0.1
    t_fut = torch.arange(1, TF + 1, dtype=torch.float32) * 0.1
    speed = 3 + 7 * torch.rand(b, 2, 1, generator=gen)
    obs = torch.zeros(b, 2, TP, 2)
    obs[:, 0, :, 0] = -10 + speed[:, 0] * t_obs
    obs[:, 1, :, 1] = -10 + speed[:, 1] * t_obs
    valid = torch.ones(b, 2, TP)
    scale = torch.tensor([0.8, 1.0, 1.2]).reshape(1, P, 1)
    plans = torch.zeros(b, P, TF, 2)
    plans[..., 0] = -10 + speed[:, :1] * scale * t_fut
    truths = torch.zeros(b, P, TF, 2)
    truths[..., 1] = speed[:, 1:] * scale.flip(1) * t_fut
    plan_start = obs[:, 0, -1]
    optimal = torch.randint(0, P, (b,), generator=gen)
    # Offsets from the object's start, as the Rust loss works.
    origin = obs[:, 1, -1].reshape(b, 1, 1, 2)
    return obs, valid, plans - origin, plan_start - origin[:, 0, 0], truths, optimal


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--batch", type=int, default=96)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--warmup", type=int, default=50)
    ap.add_argument(
        "--forward-only",
        action="store_true",
        help="time the evaluation-mode forward pass alone (inference: torch.inference_mode, "
        "no dropout), as predictor's inference bench does with --batch 1",
    )
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    gen = torch.Generator().manual_seed(0)
    model = Tip()
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    obs, valid, plans, plan_start, truths, optimal = batch(args.batch, gen)

    if args.forward_only:
        model.eval()

        def step():
            with torch.inference_mode():
                model(obs, valid, plans)

        best, best_cpu = timed(step, args)
        print(
            f"pytorch {torch.__version__} batch {args.batch} threads {args.threads} forward only: "
            f"{best * 1e6:.1f} us/pass, {best * 1e6 / (3 * args.batch):.1f} us per (case, plan), "
            f"cpu {best_cpu * 1e6:.1f} us/pass, {best_cpu * 1e6 / (3 * args.batch):.1f} us per (case, plan)"
        )
        return

    def step():
        offsets, logits = model(obs, valid, plans)
        opt.zero_grad(set_to_none=True)
        loss(offsets, logits, plans, plan_start, truths, optimal).backward()
        opt.step()

    best, best_cpu = timed(step, args)
    print(
        f"pytorch {torch.__version__} batch {args.batch} threads {args.threads}: "
        f"{best * 1e3:.3f} ms/step, {args.batch / best:,.0f} examples/s, "
        f"cpu {best_cpu * 1e3:.3f} ms/step"
    )


if __name__ == "__main__":
    main()
