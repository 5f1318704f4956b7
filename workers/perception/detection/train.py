"""Train the region classifier on rendered views of the built-in scenes.

    python -m workers.perception.detection.train [--seeds 100-123] [--epochs 25] [--out PATH]

Views come from `renders.scene_views` (cameras around every goal object, trial seeds distinct
from the benchmark's 0-9); each colour region the detector would propose is labelled with the
category of the goal object covering at least half of it, else "other". Reproducible from its
seed; writes the weights with their training report.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

from workers.perception.detection.classifier import CLASSES, WEIGHTS, RegionNet
from workers.perception.detection.regions import propose
from workers.perception.detection.renders import SCENES, scene_views
from workers.perception.detection.vocabulary import CHROMATIC

OTHER = CLASSES.index("other")


def region_dataset(seeds: list[int], per_object: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """Crops (N, 4, 32, 32) and labels (N,) from every scene at every seed."""
    crops, labels = [], []
    for seed in seeds:
        for scene in SCENES:
            for lv in scene_views(scene, seed, per_object=per_object, min_pixels=60):
                for r in propose(lv.view.rgb, CHROMATIC):
                    label = OTHER
                    for name, m in lv.objects.items():
                        if (r.mask & m).sum() >= 0.5 * r.area:
                            cat = lv.categories[name]
                            label = CLASSES.index(cat) if cat in CLASSES else OTHER
                    crops.append(r.crop)
                    labels.append(label)
    return np.stack(crops), np.array(labels, dtype=np.int64)


def train(
    x: np.ndarray, y: np.ndarray, epochs: int = 25, seed: int = 0, width: int = 24
) -> tuple[RegionNet, dict[str, float]]:
    """Train with Adam and class-balanced weights on 85 % of the regions; report accuracy on the
    held-out 15 %."""
    torch.manual_seed(seed)
    torch.set_num_threads(2)
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(x))
    n_val = max(1, int(0.15 * len(x)))
    val, tr = order[:n_val], order[n_val:]
    counts = np.bincount(y[tr], minlength=len(CLASSES)).astype(float)
    weights = torch.tensor(counts.sum() / np.maximum(counts, 1) / len(CLASSES), dtype=torch.float32)
    net = RegionNet(width)
    opt = torch.optim.Adam(net.parameters(), lr=2e-3, weight_decay=1e-4)
    loss_fn = nn.CrossEntropyLoss(weight=weights)
    xt, yt = torch.from_numpy(x), torch.from_numpy(y)
    for _ in range(epochs):
        net.train()
        for batch in np.array_split(rng.permutation(tr), max(1, len(tr) // 128)):
            xb = xt[batch]
            flip = torch.rand(len(batch)) < 0.5
            xb = torch.where(flip[:, None, None, None], xb.flip(-1), xb)
            gain = 0.8 + 0.4 * torch.rand(len(batch), 1, 1, 1)
            xb = torch.cat([(xb[:, :3] * gain).clamp(0, 1), xb[:, 3:]], dim=1)
            opt.zero_grad()
            loss = loss_fn(net(xb), yt[batch])
            loss.backward()
            opt.step()
    net.eval()
    with torch.inference_mode():
        pred = net(xt[val]).argmax(1).numpy()
    acc = float((pred == y[val]).mean())
    objects = y[val] != OTHER
    report = {
        "regions": float(len(x)),
        "val_accuracy": acc,
        "val_object_recall": float((pred[objects] == y[val][objects]).mean())
        if objects.any()
        else 0.0,
        "val_other_precision": float((y[val][pred == OTHER] == OTHER).mean())
        if (pred == OTHER).any()
        else 0.0,
    }
    return net, report


def save(net: RegionNet, path: Path, report: dict[str, float]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().clone() for k, v in net.state_dict().items()}
    state["_width"] = torch.tensor(net.width)
    torch.save(state, path)
    path.with_suffix(".json").write_text(json.dumps(report, indent=2))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", default="100-123", help="trial seeds, A-B inclusive")
    ap.add_argument("--epochs", type=int, default=25)
    ap.add_argument("--out", default=str(WEIGHTS))
    args = ap.parse_args()
    a, b = (int(v) for v in args.seeds.split("-"))
    t0 = time.perf_counter()
    x, y = region_dataset(list(range(a, b + 1)))
    t1 = time.perf_counter()
    net, report = train(x, y, args.epochs)
    report.update(
        {
            "seeds": args.seeds,
            "epochs": args.epochs,
            "data_s": t1 - t0,
            "train_s": time.perf_counter() - t1,
            "per_class": {c: int((y == i).sum()) for i, c in enumerate(CLASSES)},  # type: ignore[dict-item]
        }
    )
    save(net, Path(args.out), report)
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
