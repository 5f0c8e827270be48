"""Figures of the inversion: posterior marginals against the prior, tracks over time."""
from __future__ import annotations


from .prior import HIGH, LOW, NAMES

__all__ = ["plot_marginals", "plot_track"]


def _plt():
    import matplotlib
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    return plt


def plot_marginals(result, path, truth=None) -> None:
    """Histogram of each parameter's posterior draws over its prior range (the box prior's
    uniform density drawn flat), the 90 % interval shaded; ``truth`` (6,) marked if given."""
    plt = _plt()
    fig, axes = plt.subplots(2, 3, figsize=(10, 5.5))
    iv = result.interval(0.9)
    for j, ax in enumerate(axes.flat):
        lo, hi = LOW[j], HIGH[j]
        ax.hist(result.samples[:, j], bins=40, range=(lo, hi), density=True, color="C0", alpha=0.7,
                label="posterior")
        ax.axhline(1.0 / (hi - lo), color="0.4", ls="--", label="box prior")
        ax.axvspan(iv[0, j], iv[1, j], color="C0", alpha=0.12)
        if truth is not None:
            ax.axvline(truth[j], color="C3", label="truth")
        ax.set_xlabel(NAMES[j] + (" [Pa]" if NAMES[j] == "ps" else " activation"))
        ax.set_yticks([])
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(f"posterior marginals, vowel /{result.vowel}/ "
                 f"({'calibrated' if result.calibrated else 'level-free'})")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_track(track, path, truth_times=None, truth=None, names=NAMES) -> None:
    """Posterior mean and 90 % band of each parameter against time; true trajectories
    ``truth`` (k, 6) at ``truth_times`` (k,) if given."""
    plt = _plt()
    fig, axes = plt.subplots(2, 3, figsize=(10, 5.5), sharex=True)
    for j, ax in enumerate(axes.flat):
        ax.fill_between(track.times, track.lower[:, j], track.upper[:, j], color="C0", alpha=0.2, label="90 %")
        ax.plot(track.times, track.mean[:, j], color="C0", label="posterior mean")
        if truth is not None:
            ax.plot(truth_times, truth[:, j], color="C3", label="truth")
        ax.set_ylim(LOW[j], HIGH[j])
        ax.set_title(names[j], fontsize=9)
    for ax in axes[1]:
        ax.set_xlabel("time [s]")
    axes.flat[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
