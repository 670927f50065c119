#!/usr/bin/python3
"""Trains the CNN descriptor (thesis sec. 4.3) on patch pairs exported by
`firebot cnn-patches`, reports ROC/AUC (eqs. 37-38) and exports ONNX.

Run with Debian's interpreter (/usr/bin/python3: python3-torch, python3-onnx,
python3-numpy). Example (scripts/train_cnn.sh runs the shipped configuration):

  /usr/bin/python3 cnn/train.py --train P/cold-1 P/warm-1 --val P/cold-3 \
      --unseen P/hot-3 --out cnn/models/cnn32_d128.onnx --epochs 8

Data: each folder holds left.npy / right.npy (uint8, N x S x S; row i of both
is a true stereo match), group.npy (the stereo pair of each row) and
position.npy (left keypoint). Non-matches are made by shuffling the right
patches within a stereo pair (sec. 4.3.2), never closer than --min-distance px
to the true match; the validation and unseen sets use one fixed shuffle, the
training set a new one every epoch.

Losses:
  contrastive (eq. 36, the thesis): on the L2 distance d of unit descriptors,
    L = y d^2 / 2 + (1 - y) max(m - d, 0)^2 / 2, y = 1 for a match, m = 1.0.
    (Eq. 36 as printed writes the match term with (1 - y); with y = 1 for a
    match that would pull non-matches together, so we read it as Hadsell et
    al.'s form, which the cited source uses.)
  triplet (eq. 8, the thesis's future work, sec. 8): max(0, d(a,p) - d(a,n) + t)
    with the hardest non-matching right patch of the batch as n, t = 1.0.
Optimiser: Adam with table 8's settings (lr, eps = 0.5, betas 0.9/0.999),
L2 regularisation 0.001 on the weights, batch 128.
"""

import argparse
import json
import os
import sys
import time

import numpy as np
import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from export import export_onnx  # noqa: E402
from model import DescriptorNet, standardise  # noqa: E402


# ---- data ---------------------------------------------------------------------

class PatchSet:
    """Matching patch pairs of one or more exporter folders."""

    def __init__(self, folders, max_pairs=0, seed=0):
        lefts, rights, groups, positions, metas = [], [], [], [], []
        offset = 0
        for folder in folders:
            left = np.load(os.path.join(folder, "left.npy"))
            right = np.load(os.path.join(folder, "right.npy"))
            group = np.load(os.path.join(folder, "group.npy")).astype(np.int64)
            position = np.load(os.path.join(folder, "position.npy")).astype(np.int64)
            if not (left.shape == right.shape and left.shape[0] == group.shape[0] == position.shape[0]):
                raise SystemExit(f"error: {folder}: left/right/group/position.npy disagree in length or shape")
            with open(os.path.join(folder, "meta.json")) as f:
                metas.append(json.load(f))
            lefts.append(left)
            rights.append(right)
            groups.append(group + offset)
            positions.append(position)
            offset += int(group.max()) + 1
        self.left = np.concatenate(lefts)
        self.right = np.concatenate(rights)
        self.group = np.concatenate(groups)
        self.position = np.concatenate(positions)
        if max_pairs and len(self.left) > max_pairs:
            keep = np.sort(np.random.default_rng(seed).choice(len(self.left), max_pairs, replace=False))
            self.left, self.right = self.left[keep], self.right[keep]
            self.group, self.position = self.group[keep], self.position[keep]
        self.size = self.left.shape[1]
        self.folders = list(folders)
        self.metas = metas

    def __len__(self):
        return len(self.left)

    def shuffled_partners(self, rng, min_distance):
        """For each row i, a row j of the same stereo pair whose keypoint lies at
        least min_distance px from i's (a non-match); -1 where there is none."""
        partner = np.full(len(self), -1, dtype=np.int64)
        order = np.argsort(self.group, kind="stable")
        bounds = np.flatnonzero(np.diff(self.group[order])) + 1
        for rows in np.split(order, bounds):
            if len(rows) < 2:
                continue
            for _ in range(4):  # a few reshuffles for the rows still without a partner
                unpaired = rows[partner[rows] < 0]
                if len(unpaired) == 0:
                    break
                candidates = rng.choice(rows, len(unpaired))
                far = np.hypot(*(self.position[unpaired] - self.position[candidates]).T) >= min_distance
                partner[unpaired[far]] = candidates[far]
        return partner


def to_tensor(patches):
    return standardise(torch.from_numpy(np.ascontiguousarray(patches)))


# ---- losses and metrics -----------------------------------------------------------

def contrastive_loss(d, y, margin):
    return (y * d.pow(2) + (1 - y) * F.relu(margin - d).pow(2)).mean() / 2


def hardest_triplet_loss(a, p, margin, groups, positions, min_distance):
    """Eq. 8 with the hardest in-batch non-match of each anchor (a right patch
    of another keypoint, at least min_distance px away when from the same pair)."""
    dist = torch.cdist(a, p)
    same_pair = groups[:, None] == groups[None, :]
    near = torch.cdist(positions.float(), positions.float()) < min_distance
    invalid = torch.eye(len(a), dtype=torch.bool) | (same_pair & near)
    negative = dist.masked_fill(invalid, float("inf")).min(dim=1).values
    return F.relu(dist.diagonal() - negative + margin).mean()


def l2_penalty(net, weight):
    return weight * sum((p ** 2).sum() for name, p in net.named_parameters() if name.endswith("weight") and p.dim() > 1)


def roc_auc(scores, labels):
    """AUC (Mann-Whitney, ties counted half) and the ROC curve (eqs. 37-38) of
    scores where higher means 'match'."""
    scores, labels = np.asarray(scores, dtype=np.float64), np.asarray(labels, dtype=bool)
    order = np.argsort(-scores, kind="stable")
    s, y = scores[order], labels[order]
    distinct = np.r_[np.flatnonzero(np.diff(s)), len(s) - 1]
    tp = np.cumsum(y)[distinct]
    fp = np.cumsum(~y)[distinct]
    tpr = np.r_[0.0, tp / max(1, y.sum())]
    fpr = np.r_[0.0, fp / max(1, (~y).sum())]
    auc = float(np.trapz(tpr, fpr))
    return auc, fpr, tpr


@torch.no_grad()
def describe_all(net, patches, batch=1024):
    net.eval()
    out = [net.describe(to_tensor(patches[i:i + batch])) for i in range(0, len(patches), batch)]
    return torch.cat(out)


@torch.no_grad()
def evaluate(net, data, min_distance, seed):
    """AUC and ROC on all matches and as many shuffled non-matches, the
    accuracy at the best distance threshold and the FPR at 95 % TPR."""
    partner = data.shuffled_partners(np.random.default_rng(seed), min_distance)
    keep = partner >= 0
    left = describe_all(net, data.left)
    right = describe_all(net, data.right)
    d_match = (left - right).norm(dim=1).numpy()
    d_non = (left[keep] - right[partner[keep]]).norm(dim=1).numpy()
    scores = -np.r_[d_match, d_non]
    labels = np.r_[np.ones(len(d_match), bool), np.zeros(len(d_non), bool)]
    auc, fpr, tpr = roc_auc(scores, labels)
    accuracy = float(np.max((tpr * labels.sum() + (1 - fpr) * (~labels).sum()) / len(labels)))
    fpr95 = float(fpr[np.searchsorted(tpr, 0.95)])
    grid = np.linspace(0, 1, 51)
    return {"auc": auc, "accuracy": accuracy, "fpr_at_tpr95": fpr95, "matches": int(len(d_match)),
            "non_matches": int(len(d_non)), "roc": {"fpr": grid.tolist(), "tpr": np.interp(grid, fpr, tpr).tolist()}}


# ---- training ---------------------------------------------------------------------

def train(args):
    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    torch.set_num_threads(args.threads)
    data = PatchSet(args.train, args.max_pairs, args.seed)
    if data.size != args.input_size:
        raise SystemExit(f"error: training patches are {data.size} px, --input-size is {args.input_size}")
    # A cap on the evaluation sets keeps the slow plain network's evaluation affordable.
    val = PatchSet(args.val, args.max_val_pairs, args.seed + 2) if args.val else None
    unseen = PatchSet(args.unseen, args.max_val_pairs, args.seed + 3) if args.unseen else None
    net = DescriptorNet(args.input_size, args.descriptor_size, args.widths, strided=not args.plain)
    optimiser = torch.optim.Adam(net.parameters(), lr=args.lr, eps=args.adam_eps, betas=(0.9, 0.999))
    history = []
    print(f"train: {len(data)} matching pairs, {net.macs() / 1e6:.2f} M MACs per patch, loss {args.loss}", flush=True)
    started = time.time()
    for epoch in range(1, args.epochs + 1):
        net.train()
        partner = data.shuffled_partners(rng, args.min_distance)
        order = rng.permutation(len(data))
        losses = []
        for begin in range(0, len(order), args.batch):
            rows = order[begin:begin + args.batch]
            if len(rows) < 2:
                continue
            if args.loss == "contrastive":
                # Half matches, half shuffled non-matches, as the thesis's balanced set.
                half = len(rows) // 2
                non = rows[half:][partner[rows[half:]] >= 0]
                right_rows = np.r_[rows[:half], partner[non]]
                rows = np.r_[rows[:half], non]
                y = torch.tensor(np.r_[np.ones(half), np.zeros(len(non))], dtype=torch.float32)
                both = net(to_tensor(np.concatenate([data.left[rows], data.right[right_rows]])))
                both = F.normalize(both, dim=1)
                a, b = both[:len(rows)], both[len(rows):]
                loss = contrastive_loss((a - b).norm(dim=1), y, args.margin)
            else:
                both = F.normalize(net(to_tensor(np.concatenate([data.left[rows], data.right[rows]]))), dim=1)
                a, p = both[:len(rows)], both[len(rows):]
                loss = hardest_triplet_loss(a, p, args.margin, torch.from_numpy(data.group[rows]),
                                            torch.from_numpy(data.position[rows]), args.min_distance)
            total = loss + l2_penalty(net, args.l2)
            optimiser.zero_grad()
            total.backward()
            optimiser.step()
            losses.append(float(loss))
        record = {"epoch": epoch, "loss": float(np.mean(losses)), "seconds": time.time() - started}
        if val is not None:
            record["val_auc"] = evaluate(net, val, args.min_distance, args.seed + 1)["auc"]
        history.append(record)
        print(json.dumps(record), flush=True)
    train_seconds = time.time() - started

    report = {
        "schema": "firebot.cnn_training/1",
        "command": " ".join(sys.argv),
        "model": {"input_size": args.input_size, "descriptor_size": args.descriptor_size,
                  "widths": list(args.widths), "strided": not args.plain, "macs_per_patch": net.macs(),
                  "parameters": sum(p.numel() for p in net.parameters())},
        "training": {"loss": args.loss, "margin": args.margin, "lr": args.lr, "adam_eps": args.adam_eps,
                     "l2": args.l2, "batch": args.batch, "epochs": args.epochs, "seed": args.seed,
                     "threads": args.threads, "pairs": len(data), "folders": data.folders,
                     "seconds": train_seconds},
        "history": history,
    }
    for name, subset in (("validation", val), ("unseen", unseen)):
        if subset is not None:
            report[name] = evaluate(net, subset, args.min_distance, args.seed + 1)
            report[name]["folders"] = subset.folders
            report[name]["heat_levels"] = sorted({d["heat_level"] for m in subset.metas for d in m["datasets"]
                                                 if d.get("heat_level")})
            print(f"{name}: AUC {report[name]['auc']:.5f}, accuracy {report[name]['accuracy']:.4f}, "
                  f"FPR@95%TPR {report[name]['fpr_at_tpr95']:.4f}", flush=True)

    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    report["onnx_operators"] = export_onnx(net, args.out)
    write_check(net, val if val is not None else data, args.out)
    with open(os.path.splitext(args.out)[0] + ".json", "w") as f:
        json.dump(report, f, indent=1)
    print(f"wrote {args.out} and {os.path.splitext(args.out)[0]}.json", flush=True)


def write_check(net, data, onnx_path, count=4):
    """A few patches with torch's descriptors (<model>.check.json): the C++
    tests feed them to the plugin and expect the same numbers from cv::dnn."""
    patches = data.left[:count]
    descriptors = describe_all(net, patches).numpy()
    check = {"schema": "firebot.cnn_check/1", "size": int(patches.shape[1]),
             "patches": patches.reshape(len(patches), -1).astype(int).tolist(),
             "descriptors": descriptors.astype(float).tolist()}
    with open(os.path.splitext(onnx_path)[0] + ".check.json", "w") as f:
        json.dump(check, f)


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--train", nargs="+", required=True, help="exporter folders for training")
    p.add_argument("--val", nargs="*", default=[], help="exporter folders for validation (other seeds)")
    p.add_argument("--unseen", nargs="*", default=[], help="exporter folders of a heat level not trained on")
    p.add_argument("--out", required=True, help="ONNX file to write (also <name>.json, <name>.check.json)")
    p.add_argument("--input-size", type=int, default=32, choices=(32, 64))
    p.add_argument("--descriptor-size", type=int, default=128)
    p.add_argument("--widths", type=lambda s: tuple(int(x) for x in s.split(",")), default=(8, 16, 32),
                   help="filters of the three pairs of 3x3 convolutions (thesis: 32,64,128)")
    p.add_argument("--plain", action="store_true", help="no striding: the thesis's unstrided network (slow)")
    p.add_argument("--loss", choices=("contrastive", "triplet"), default="contrastive")
    p.add_argument("--margin", type=float, default=1.0)
    p.add_argument("--lr", type=float, default=0.1, help="Adam learning rate (table 8: 0.1 for 32 px)")
    p.add_argument("--adam-eps", type=float, default=0.5, help="Adam epsilon (table 8: 0.5)")
    p.add_argument("--l2", type=float, default=0.001, help="L2 regularisation of the weights")
    p.add_argument("--batch", type=int, default=128)
    p.add_argument("--epochs", type=int, default=10)
    p.add_argument("--max-pairs", type=int, default=0, help="use at most this many training pairs (0 = all)")
    p.add_argument("--max-val-pairs", type=int, default=0,
                   help="evaluate on at most this many validation / unseen pairs each (0 = all)")
    p.add_argument("--min-distance", type=float, default=4.0, help="px between a non-match and the true match")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--threads", type=int, default=2, help="torch threads (at most 2 on a shared machine)")
    return p.parse_args(argv)


if __name__ == "__main__":
    train(parse_args())
