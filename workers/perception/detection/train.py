"""Train the region classifier on rendered views of procedural scenes of the generator's train
split (`sim_backend.scenes.generator`, seeds 0-9,999), its epochs and width chosen on the dev
split (10,000-19,999); the built-in scenes and the test split are never used.

    python -m workers.perception.detection.train [--train 0-999] [--dev 10000-10099]
        [--epochs 30] [--out PATH]

Views come from `renders.scene_views` (cameras around every object of a scene); every region
the detector would propose in any colour band is labelled with the category of the object
covering at least half of it, else "other" (`OTHER_PER_VIEW` of those are kept per view: they
outnumber objects ten to one). Reproducible from its seeds; writes the weights with their
training report.
"""

from __future__ import annotations

import argparse
import json
import time
from multiprocessing import Pool
from pathlib import Path

import numpy as np
import torch
from torch import nn

from sim_backend.scenes.generator import generate
from workers.perception.detection.classifier import CLASSES, GENERATED_WEIGHTS, RegionNet
from workers.perception.detection.regions import propose
from workers.perception.detection.renders import scene_views
from workers.perception.detection.vocabulary import BANDS

OTHER = CLASSES.index("other")
OTHER_PER_VIEW = 4  # "other" regions kept per view, at random (pieces of the table and wall abound)


def scene_regions(seed: int, per_object: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Crops (N, 4, 32, 32) and labels (N,) of the generated scene `seed`."""
    crops, labels = [], []
    rng = np.random.default_rng([seed, 11])
    for lv in scene_views(generate(seed), seed, per_object=per_object, min_pixels=60):
        others = []
        for r in propose(lv.view.rgb, tuple(BANDS), cut_large=True):
            label = OTHER
            for name, m in lv.objects.items():
                if (r.mask & m).sum() >= 0.5 * r.area:
                    label = CLASSES.index(lv.categories[name])
            if label == OTHER:
                others.append(r.crop)
                continue
            crops.append(r.crop)
            labels.append(label)
        for k in rng.permutation(len(others))[:OTHER_PER_VIEW]:
            crops.append(others[int(k)])
            labels.append(OTHER)
    if not crops:
        return np.zeros((0, 4, 32, 32), np.float32), np.zeros(0, np.int64)
    return np.stack(crops), np.array(labels, dtype=np.int64)


def region_dataset(seeds: list[int], processes: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Crops and labels of every generated scene in `seeds`, rendered in `processes`."""
    with Pool(processes) as pool:
        parts = pool.map(scene_regions, seeds, chunksize=4)
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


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
    net = RegionNet(width, cut_large=True)  # its regions include pieces of too-large ones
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
    meta = {
        "classes": list(net.classes),
        "bands": list(net.bands),
        "cut_large": net.cut_large,
        **report,
    }
    path.with_suffix(".json").write_text(json.dumps(meta, indent=2))


def _seeds(text: str) -> list[int]:
    a, b = (int(v) for v in text.split("-"))
    return list(range(a, b + 1))


def cached_dataset(seeds: str, cache: Path | None) -> tuple[np.ndarray, np.ndarray, float]:
    """The regions of generated scenes `seeds` ("A-B"), from `cache` (an .npz) when it holds
    them, else rendered (and written there); the seconds rendering took (0 from the cache)."""
    if cache is not None and cache.exists():
        data = np.load(cache)
        if str(data["seeds"]) == seeds:
            return data["x"], data["y"], 0.0
    t0 = time.perf_counter()
    x, y = region_dataset(_seeds(seeds))
    if cache is not None:
        cache.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(cache, x=x.astype(np.float16), y=y, seeds=seeds)
    return x, y, time.perf_counter() - t0


def accuracy(net: RegionNet, x: np.ndarray, y: np.ndarray) -> dict[str, float]:
    """Region accuracy, object recall (objects named right) and "other" precision on (x, y)."""
    with torch.inference_mode():
        pred = torch.cat(
            [net(torch.from_numpy(b)).argmax(1) for b in np.array_split(x, max(1, len(x) // 512))]
        ).numpy()
    objects = y != OTHER
    return {
        "accuracy": float((pred == y).mean()),
        "object_recall": float((pred[objects] == y[objects]).mean()) if objects.any() else 0.0,
        "other_precision": float((y[pred == OTHER] == OTHER).mean())
        if (pred == OTHER).any()
        else 0.0,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--train", default="0-999", help="train-split generator seeds, A-B")
    ap.add_argument("--dev", default="10000-10099", help="dev-split generator seeds, A-B")
    ap.add_argument("--epochs", type=int, default=30)
    ap.add_argument("--width", type=int, default=24)
    ap.add_argument("--cache", default="out/detection", help="folder for the rendered regions")
    ap.add_argument("--out", default=str(GENERATED_WEIGHTS))
    args = ap.parse_args()
    cache = Path(args.cache) if args.cache else None
    x, y, data_s = cached_dataset(args.train, cache and cache / "regions_train.npz")
    xd, yd, dev_s = cached_dataset(args.dev, cache and cache / "regions_dev.npz")
    t1 = time.perf_counter()
    net, report = train(x.astype(np.float32), y, args.epochs, width=args.width)
    report.update({f"dev_{k}": v for k, v in accuracy(net, xd.astype(np.float32), yd).items()})
    report.update(
        {
            "train_seeds": args.train,
            "dev_seeds": args.dev,
            "epochs": args.epochs,
            "width": args.width,
            "data_s": data_s + dev_s,
            "train_s": time.perf_counter() - t1,
            "per_class": {c: int((y == i).sum()) for i, c in enumerate(CLASSES)},  # type: ignore[dict-item]
        }
    )
    save(net, Path(args.out), report)
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
