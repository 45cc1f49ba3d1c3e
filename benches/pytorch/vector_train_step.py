"""PyTorch 2.x CPU reference for tipsim's vector backbone training step, for the speed
comparison in benches/results/speed.md (not part of the test suite).

The same model as predictor/src/model/vector.rs with its default sizes (tokens H = 64, point
layers 32, 3 attention layers of 4 heads, decoder 128, K = 6, T_p = 11, T_f = 80, planning
head with three plans, dropout 0.1 on the decoder's input): agent and map polylines through
PointNet encoders (two point layers with ReLU, max over the valid points, one layer), agents
attending (pre-norm) to agents and map elements, the object's and the ego's tokens with the
plan's encoding decoded to K offsets in the object's frame and turned back into the case
frame (x 10 m). The same loss as tip_train_step.py (winner-takes-all L_acc plus alpha = 20
times L_task with u_P) and Adam at lr 1e-3.

Inputs are random, in the shapes and fill of the synthetic set (measured on its cases): 2
agents (ego, object) of 11 observed steps; 64 map elements of up to 11 points (the map budget's
20 points every 2 m, and the last), about 61 elements per case and 10 points per element
valid. Masked points are set to 0 after the point layers' ReLU, which gives the same max as
the Rust model's packed points. Only the time per step matters here.

    python3 benches/pytorch/vector_train_step.py --batch 32 --threads 1
    python3 benches/pytorch/vector_train_step.py --batch 96 --threads 2
    python3 benches/pytorch/vector_train_step.py --forward-only --batch 1 --threads 1  # inference

Prints the mean wall time per step (ms), examples per second, and the process CPU time per
step (all threads) over `--steps` timed steps after `--warmup` steps, best of `--repeats` runs.
"""

import argparse

import torch
from torch import nn

from timing import timed

H, PH, DH, LAYERS, HEADS = 64, 32, 128, 3, 4
TP, TF, K, P = 11, 80, 6, 3
A, M, PTS = 2, 64, 11
AGENT_F, MAP_F = 17, 9
ALPHA, BETA, D_SAFE, EPS = 20.0, 5.0, 3.64, 1e-12


class PointNet(nn.Module):
    def __init__(self, features):
        super().__init__()
        self.point1 = nn.Linear(features, PH)
        self.point2 = nn.Linear(PH, H)
        self.out = nn.Linear(H, H)

    def forward(self, x, valid):
        h = torch.relu(self.point2(torch.relu(self.point1(x))))
        h = h * valid.unsqueeze(-1)
        return self.out(h.max(-2).values)


class Block(nn.Module):
    def __init__(self):
        super().__init__()
        self.norm_q, self.norm_kv, self.norm_ff = nn.LayerNorm(H), nn.LayerNorm(H), nn.LayerNorm(H)
        self.q, self.kv, self.out = nn.Linear(H, H), nn.Linear(H, 2 * H), nn.Linear(H, H)
        self.ff1, self.ff2 = nn.Linear(H, 2 * H), nn.Linear(2 * H, H)

    def forward(self, x, m, key_bias, query_on):
        b, d = x.shape[0], H // HEADS
        tokens = torch.cat([x, m], 1)
        q = self.q(self.norm_q(x)).reshape(b, A, HEADS, d).transpose(1, 2)
        k, v = self.kv(self.norm_kv(tokens)).chunk(2, -1)
        k = k.reshape(b, A + M, HEADS, d).transpose(1, 2)
        v = v.reshape(b, A + M, HEADS, d).transpose(1, 2)
        s = q @ k.transpose(-1, -2) / d**0.5 + key_bias
        o = (torch.softmax(s, -1) @ v).transpose(1, 2).reshape(b, A, H) * query_on
        x = x + self.out(o)
        return x + self.ff2(torch.relu(self.ff1(self.norm_ff(x))))


class Vector(nn.Module):
    def __init__(self):
        super().__init__()
        self.agents, self.map = PointNet(AGENT_F), PointNet(MAP_F)
        self.layers = nn.ModuleList(Block() for _ in range(LAYERS))
        self.norm = nn.LayerNorm(H)
        self.embed, self.task_hidden = nn.Linear(2 * TF, H), nn.Linear(H, H)
        self.hidden, self.hidden2 = nn.Linear(3 * H, DH), nn.Linear(DH, DH)
        self.traj, self.logits = nn.Linear(DH, K * TF * 2), nn.Linear(DH, K)
        self.drop = nn.Dropout(0.1)

    def forward(self, agents, agent_valid, map_points, map_valid, plans_local, rot):
        b = agents.shape[0]
        x = self.agents(agents, agent_valid)
        m = self.map(map_points, map_valid)
        keys = torch.cat([agent_valid.any(-1), map_valid.any(-1)], 1)
        key_bias = torch.where(keys, 0.0, -1e9).reshape(b, 1, 1, A + M)
        query_on = agent_valid.any(-1).float().unsqueeze(-1)
        for layer in self.layers:
            x = layer(x, m, key_bias, query_on)
        x = self.norm(x)
        v = torch.relu(self.task_hidden(torch.relu(self.embed(plans_local))))
        ctx = torch.cat([x[:, 1:2].expand(b, P, H), x[:, 0:1].expand(b, P, H), v], 2)
        d = torch.relu(self.hidden2(torch.relu(self.hidden(self.drop(ctx)))))
        local = self.traj(d).reshape(b, P, K, TF, 2)
        c, s = rot[:, 0].reshape(b, 1, 1, 1), rot[:, 1].reshape(b, 1, 1, 1)
        lx, ly = local[..., 0], local[..., 1]
        offsets = torch.stack([c * lx - s * ly, s * lx + c * ly], -1) * 10.0
        return offsets, self.logits(d)


def norm(d):
    return torch.sqrt((d * d).sum(-1) + EPS)


def loss(offsets, logits, plans, plan_start, truths, optimal):
    b = offsets.shape[0]
    log_w = torch.log_softmax(logits, -1)
    ade = norm(offsets - truths.unsqueeze(2)).mean(-1)
    best = ade.detach().argmin(-1, keepdim=True)
    acc = (ade.gather(-1, best) - log_w.gather(-1, best)).mean()
    w = log_w.exp()
    closest = norm(offsets - plans.unsqueeze(2)).min(-1).values
    safety = torch.clamp((closest * w).sum(-1), max=D_SAFE)
    path = torch.cat([plan_start.reshape(b, 1, 1, 2).expand(b, P, 1, 2), plans], 2)
    efficiency = norm(path[:, :, 1:] - path[:, :, :-1]).sum(-1)
    u = efficiency + BETA * safety
    task = -torch.softmax(u, -1).gather(-1, optimal.unsqueeze(1)).mean()
    return acc + ALPHA * task


def batch(b, gen):
    agents = torch.randn(b, A, TP, AGENT_F, generator=gen)
    agent_valid = torch.ones(b, A, TP)
    map_points = torch.randn(b, M, PTS, MAP_F, generator=gen)
    # About 61 of 64 elements and 10 of 11 points valid, as on the synthetic set.
    element_on = torch.rand(b, M, 1, generator=gen) < 61 / 64
    point_on = torch.rand(b, M, PTS, generator=gen) < 10 / 11
    point_on[..., 0] = True
    map_valid = (element_on & point_on).float()
    t = torch.arange(1, TF + 1, dtype=torch.float32) * 0.1
    speed = 3 + 7 * torch.rand(b, 1, 1, generator=gen)
    scale = torch.tensor([0.8, 1.0, 1.2]).reshape(1, P, 1)
    plans = torch.zeros(b, P, TF, 2)
    plans[..., 0] = -10 + speed * scale * t
    truths = torch.zeros(b, P, TF, 2)
    truths[..., 1] = speed * scale.flip(1) * t
    plan_start = torch.tensor([-10.0, 0.0]).expand(b, 2)
    optimal = torch.randint(0, P, (b,), generator=gen)
    angle = torch.rand(b, generator=gen) * 6.283
    rot = torch.stack([angle.cos(), angle.sin()], 1)
    plans_local = (plans / 10.0).reshape(b, P, 2 * TF)
    return (agents, agent_valid, map_points, map_valid, plans_local, rot), (
        plans, plan_start, truths, optimal)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--warmup", type=int, default=10)
    ap.add_argument(
        "--forward-only",
        action="store_true",
        help="time the evaluation-mode forward pass alone (inference: torch.inference_mode, "
        "no dropout), as predictor's inference bench does with --batch 1",
    )
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    gen = torch.Generator().manual_seed(0)
    model = Vector()
    print(f"parameters: {sum(p.numel() for p in model.parameters()):,}")
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    inputs, targets = batch(args.batch, gen)

    if args.forward_only:
        model.eval()

        def step():
            with torch.inference_mode():
                model(*inputs)

        best, best_cpu = timed(step, args)
        print(
            f"pytorch {torch.__version__} vector batch {args.batch} threads {args.threads} forward only: "
            f"{best * 1e6:.1f} us/pass, {best * 1e6 / (3 * args.batch):.1f} us per (case, plan), "
            f"cpu {best_cpu * 1e6:.1f} us/pass, {best_cpu * 1e6 / (3 * args.batch):.1f} us per (case, plan)"
        )
        return

    def step():
        offsets, logits = model(*inputs)
        opt.zero_grad(set_to_none=True)
        loss(offsets, logits, *targets).backward()
        opt.step()

    best, best_cpu = timed(step, args)
    print(
        f"pytorch {torch.__version__} vector batch {args.batch} threads {args.threads}: "
        f"{best * 1e3:.3f} ms/step, {args.batch / best:,.0f} examples/s, "
        f"cpu {best_cpu * 1e3:.3f} ms/step"
    )


if __name__ == "__main__":
    main()
