"""``mav-replan train``: the warm-start network of paper Section III-C, trained with torch.

Input alpha = [x_fail (7), t_fail, eta], output beta = [t2f, t3f] (s since launch), z-score
normalised, two hidden layers of 64 sigmoid units, Adam (lr 0.01), MAE loss, batch 128, 50
epochs, 90/10 split (docs/problem.md, 'Method settings'). The trained weights are exported to
the numpy :class:`~mav_replan_ros.core.planning.warmstart.MLP` (onboard inference needs no torch);
the two are checked to agree. Also written: the nearest-neighbour warm-start table (from the
training split) and the prediction-error histograms of the test split (the paper's Fig. 3).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from ..core.config.loader import default_config_dir
from ..core.config.params import load_config
from ..core.errors import InputError
from ..core.planning.nominal import nominal_track
from ..core.planning.warmstart import MLP, NeighbourWarmStart
from .dataset import read_dataset
from .records import DEVIATION_COLUMNS, INPUT_COLUMNS, SJTR_COLUMNS

OUTPUT_COLUMNS = ("t2f_s", "t3f_s")


def load_training_arrays(data_dir):
    t = read_dataset(data_dir)
    ok = np.asarray(t["converged"].to_numpy(zero_copy_only=False), bool) & np.asarray(
        t["verified"].to_numpy(zero_copy_only=False), bool
    )
    if ok.sum() < 4:
        raise InputError(f"{data_dir}: only {int(ok.sum())} converged and verified records; need at least 4")
    X = np.stack([t[c].to_numpy() for c in INPUT_COLUMNS], axis=1)[ok]
    Y = np.stack([t[c].to_numpy() for c in OUTPUT_COLUMNS], axis=1)[ok]
    u1 = np.stack(t["u1"].to_numpy(zero_copy_only=False))[ok].reshape(int(ok.sum()), -1, 3)
    u3 = np.stack(t["u3"].to_numpy(zero_copy_only=False))[ok].reshape(int(ok.sum()), -1, 3)
    t1 = t["t1f_s"].to_numpy()[ok]
    names = t.column_names
    dev = (
        np.stack([t[c].to_numpy() for c in DEVIATION_COLUMNS], axis=1)[ok]
        if all(c in names for c in DEVIATION_COLUMNS)
        else np.zeros((len(X), 7))
    )
    sjtr = None
    if all(c in names for c in SJTR_COLUMNS):  # records of format 2: the SJTR plans of rescued faults too
        sjtr = (
            np.stack([t[c].to_numpy() for c in SJTR_COLUMNS[:2]], axis=1)[ok],
            *(
                np.stack(t[c].to_numpy(zero_copy_only=False))[ok].reshape(int(ok.sum()), -1, 3)
                for c in SJTR_COLUMNS[2:]
            ),
        )
    return X, Y, u1, u3, t1, dev, len(ok), sjtr


def train(
    data_dir,
    out,
    neighbours_out=None,
    figure=None,
    epochs=50,
    seed=0,
    batch=128,
    lr=0.01,
    hidden=64,
    progress=True,
    config_dir=None,
) -> dict:
    """Train the network on ``data_dir``'s records and save it to ``out`` (with its report beside
    it, ``out.json``); ``neighbours_out``: also save the neighbour table there. ``config_dir``: the
    configuration the dataset was made with (the nominal a dispersed table measures its queries
    against); the default config if not given."""
    import torch

    t_start = time.perf_counter()
    X, Y, u1, u3, t1, dev, n_all, sjtr = load_training_arrays(data_dir)
    perm = np.random.default_rng(seed).permutation(len(X))
    n_test = max(1, len(X) // 10)
    te, tr = perm[:n_test], perm[n_test:]
    x_mean, x_std = X[tr].mean(0), X[tr].std(0) + 1e-12
    y_mean, y_std = Y[tr].mean(0), Y[tr].std(0) + 1e-12
    net, history = _fit((X[tr] - x_mean) / x_std, (Y[tr] - y_mean) / y_std, epochs, seed, batch, lr, hidden, progress)
    settings = {"hidden": [hidden, hidden], "epochs": epochs, "batch": batch, "lr": lr, "seed": seed}
    model = _as_mlp(
        net,
        X[tr],
        (x_mean, x_std, y_mean, y_std),
        settings | {"train_records": len(tr), "test_records": len(te), "dataset": str(data_dir)},
    )
    with torch.no_grad():
        y_torch = net(torch.from_numpy((X[te] - x_mean) / x_std)).numpy() * y_std + y_mean
    y_np = model.predict(X[te])
    err = y_np - Y[te]
    report = {
        "records": n_all,
        "usable": len(X),
        "train": len(tr),
        "test": len(te),
        "test_mae_s": np.abs(err).mean(0).tolist(),
        "test_p95_abs_s": np.percentile(np.abs(err), 95, axis=0).tolist(),
        "numpy_vs_torch_max_abs_s": float(np.max(np.abs(y_np - y_torch))),
        "final_train_loss": history[-1],
        "train_time_s": time.perf_counter() - t_start,
    }
    model.meta["test_mae_s"] = report["test_mae_s"]
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    model.save(out)
    if neighbours_out:
        _save_neighbours(neighbours_out, data_dir, X[tr], Y[tr], u1[tr], u3[tr], t1[tr], dev[tr], sjtr, tr, config_dir)
    if figure:
        error_histograms(err, figure)
    Path(str(out) + ".json").write_text(json.dumps(report, indent=1))
    return report


def _fit(x: np.ndarray, y: np.ndarray, epochs, seed, batch, lr, hidden, progress):
    """The paper's network (two hidden layers of sigmoid units) fitted to the standardised
    (x, y) by Adam on the L1 loss; (net, the mean loss of each epoch)."""
    import torch
    from torch import nn
    from tqdm import tqdm

    torch.manual_seed(seed)
    net = nn.Sequential(
        nn.Linear(9, hidden), nn.Sigmoid(), nn.Linear(hidden, hidden), nn.Sigmoid(), nn.Linear(hidden, 2)
    ).double()
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    loss_fn = nn.L1Loss()
    xt, yt = torch.from_numpy(x), torch.from_numpy(y)
    gen = torch.Generator().manual_seed(seed)
    history = []
    for _ in tqdm(range(epochs), desc="train", unit="epoch", disable=not progress):
        order = torch.randperm(len(xt), generator=gen)
        total = 0.0
        for k in range(0, len(xt), batch):
            idx = order[k : k + batch]
            opt.zero_grad()
            loss = loss_fn(net(xt[idx]), yt[idx])
            loss.backward()
            opt.step()
            total += loss.item() * len(idx)
        history.append(total / len(xt))
    return net, history


def _as_mlp(net, x_train: np.ndarray, scaling: tuple, meta: dict) -> MLP:
    """The torch network as the onboard numpy :class:`MLP`, with its input range and ``meta``."""
    from torch import nn

    x_mean, x_std, y_mean, y_std = scaling
    lin = [m for m in net if isinstance(m, nn.Linear)]
    return MLP(
        weights=[m.weight.detach().numpy().T.copy() for m in lin],
        biases=[m.bias.detach().numpy().copy() for m in lin],
        x_mean=x_mean,
        x_std=x_std,
        y_mean=y_mean,
        y_std=y_std,
        x_min=x_train.min(0),
        x_max=x_train.max(0),
        meta={"inputs": list(INPUT_COLUMNS), "outputs": list(OUTPUT_COLUMNS), "activation": "sigmoid"} | meta,
    )


def _save_neighbours(path, data_dir, X, Y, u1, u3, t1, dev, sjtr, tr, config_dir) -> None:
    """The neighbour table of the training records (X, Y, u1, u3, t1, dev: those records'; ``sjtr``
    all records' SJTR plans, indexed by ``tr``, or None)."""
    dispersed = bool(np.any(dev.std(axis=0) > 0.0))
    final = (Y[:, 0] - t1, Y[:, 1] - Y[:, 0], u1, u3)
    if sjtr is None:  # older records: the final plans serve both solves
        main, rescue = final, None
    else:  # the SJTR plans guess the SJTR solve, the circularised ones its P2 rescue
        ys, s1, s3 = sjtr
        main, rescue = (ys[tr, 0] - t1, ys[tr, 1] - ys[tr, 0], s1[tr], s3[tr]), final
    NeighbourWarmStart.save(
        path,
        X,
        *main,
        degree=15,
        meta={
            "inputs": list(INPUT_COLUMNS),
            "dataset": str(data_dir),
            "records": len(tr),
            "state_dispersed": dispersed,
        },
        dev=dev if dispersed else None,
        track=nominal_track(load_config(config_dir or default_config_dir())) if dispersed else None,
        rescue=rescue,
    )


def error_histograms(err: np.ndarray, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4), constrained_layout=True)
    for ax, k, name in zip(axes, range(2), ("t2f (coast end)", "t3f (orbit-burn end)")):
        e = err[:, k]
        lim = max(1e-3, np.percentile(np.abs(e), 99.5))
        ax.hist(np.clip(e, -lim, lim), bins=60, color="tab:blue", alpha=0.85)
        ax.axvline(0.0, color="k", lw=0.8)
        ax.set_title(f"error of {name}: MAE {np.abs(e).mean():.2f} s")
        ax.set_xlabel("prediction - SJTR solution [s]")
        ax.set_ylabel("test faults")
    fig.suptitle(f"Warm-start network on the test split ({len(err)} faults)")
    fig.savefig(path, dpi=120)
    plt.close(fig)
