"""Matplotlib helpers shared by the reports and benchmarks (Agg backend, PNG files)."""


def pyplot():
    """matplotlib.pyplot on the non-interactive Agg backend."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def finish(fig, ax, path, xlabel, ylabel, title, legend_fontsize, dpi, title_fontsize=None,
           grid_which="both"):
    """Label ax, grid it, add its legend, lay the figure out, write it to path and close it."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title_fontsize is None:
        ax.set_title(title)
    else:
        ax.set_title(title, fontsize=title_fontsize)
    ax.grid(True, which=grid_which, alpha=0.3)
    ax.legend(fontsize=legend_fontsize)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    pyplot().close(fig)
