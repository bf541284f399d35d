"""Result: the one result type of a run (native simulation, scenario, co-simulation).

    res = Simulator(d, 1e-4).simulate(10.0, record=["x"])
    res.t, res["x"], res.columns          # time (N,) and named columns (N, ...) on it
    res.meta                               # what produced it: {"title", "dt", "wall_s", ...}
    res.to_csv("x.csv"); res.plot("x.png"); print(res.summary())

Columns are scalars (N,), vectors (N, n) or matrices (N, n, m); ``to_csv``
writes them in the layout of ``blocks.csv_layout``. ``meta`` keys that the
summary and the plot understand (all optional): ``title``, ``dt``, ``steps``
(communication steps), ``loop_s``, ``wall_s``, ``design`` (name -> value, e.g. T),
``settle`` (label -> time: the prescribed times of the design, drawn as lines),
``settle_check`` ({"status": met|late|missed|unchecked, "text"}: whether the run met them,
systems.studies.settling),
``units`` (column -> unit, for the plot's axes),
``params`` (the parameter set), ``notes`` (caveats printed with the summary), ``messages``
(a co-simulation's log).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .csv_layout import column_names, read_csv, to_columns, write_csv


def axis_label(name: str, unit: str | None) -> str:
    """'z [1/s]'; a dimensionless unit ('1') as '[-]'; no unit known: the name alone."""
    if not unit:
        return name
    return f"{name} [{'-' if unit == '1' else unit}]"


class Result:
    def __init__(self, t, columns: dict, meta: dict | None = None, times: dict | None = None):
        self.t = np.asarray(t, dtype=float)
        self.columns = dict(columns)
        self.meta = dict(meta or {})
        self.times = times or {}        # per column, when recorders ran on their own clocks

    def __getitem__(self, name):
        try:
            return self.columns[name]
        except KeyError:
            raise KeyError(f"{name!r} was not recorded; recorded: {sorted(self.columns)}") from None

    def __contains__(self, name):
        return name in self.columns

    def keys(self):
        return self.columns.keys()

    def items(self):
        return self.columns.items()

    @property
    def params(self):
        """The parameter set the run was made with (scenario runs), else None."""
        return self.meta.get("params")

    # the co-simulation master's log and timings
    @property
    def messages(self) -> list:
        return self.meta.get("messages", [])

    @property
    def timing(self) -> dict:
        return {k: self.meta[m] for k, m in (("setup", "setup_s"), ("loop", "loop_s"), ("steps", "steps"))
                if m in self.meta}

    @classmethod
    def concat(cls, parts, meta: dict | None = None) -> "Result":
        """Join consecutive pieces of one run, dropping a row repeated at a piece boundary."""
        names = list(parts[0].keys())
        ts, cols, last = [], {n: [] for n in names}, -np.inf
        for res in parts:
            keep = res.t > last
            if not np.any(keep):
                continue
            ts.append(res.t[keep])
            for n in names:
                cols[n].append(res[n][keep])
            last = res.t[keep][-1]
        return cls(np.concatenate(ts), {n: np.concatenate(v) for n, v in cols.items()},
                   {**parts[0].meta, **(meta or {})})

    def between(self, name: str, a: float, b: float):
        """(t, values) of column ``name`` on a <= t <= b."""
        m = (self.t >= a) & (self.t <= b)
        return self.t[m], self[name][m]

    def select(self, names) -> "Result":
        """The same result with only the columns ``names`` (in that order)."""
        return Result(self.t, {n: self[n] for n in names}, self.meta, self.times)

    # --- output -------------------------------------------------------------------------
    def to_csv(self, path) -> list[str]:
        """Write ``time`` and every column ('-': stdout); return the header. The time column
        is the grid time k dt of ``meta['dt']`` (blocks.csv_layout.time_text)."""
        return write_csv(path, self.t, self.columns, dt=self.meta.get("dt"))

    @classmethod
    def from_csv(cls, path) -> "Result":
        cols = to_columns(*read_csv(path))
        return cls(cols.pop("time"), cols, {"title": str(path)})

    def plot(self, path, names=None, title: str | None = None) -> str:
        """Write the ``figure`` as a PNG; return its path."""
        fig = self.figure(names, title)
        import matplotlib.pyplot as plt

        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=110)
        plt.close(fig)
        return str(path)

    def figure(self, names=None, title: str | None = None):
        """One panel per column: vector and matrix entries as lines named in a legend
        (``theta_hat[1]``, ``Gamma[1,2]``), the y axis labelled with ``meta['units']``, the
        prescribed times of ``meta['settle']`` as vertical lines named in a legend under the
        title. Returns the matplotlib Figure (``plot`` writes it)."""
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        names = list(names or self.columns)
        ncol = 2 if len(names) > 3 else 1
        nrow = -(-len(names) // ncol)
        marks = list(self.meta.get("settle", {}).items())
        fig, axes = plt.subplots(nrow, ncol, figsize=(5.5 * ncol, 2.3 * nrow + 0.5 * bool(marks)),
                                 squeeze=False, sharex=True)
        styles = (":", "--", "-.")
        units = self.meta.get("units", {})
        mark_lines = []
        for ax, name in zip(axes.ravel(), names):
            v = np.asarray(self[name])
            labels = column_names(name, v.shape[1:])
            v = v.reshape(self.t.size, -1)
            for k in range(v.shape[1]):
                ax.plot(self.t, v[:, k], lw=0.9, label=labels[k])
            if v.shape[1] > 1:
                ax.legend(fontsize=6, ncol=min(v.shape[1], 4), loc="best", framealpha=0.7)
            ax.set_ylabel(axis_label(name, units.get(name)), fontsize=8)
            ax.grid(True, alpha=0.3)
            mark_lines = [ax.axvline(t_mark, color="0.4", ls=styles[j % 3], lw=0.8,
                                     label=f"{label} from {t_mark:.4g} s")
                          for j, (label, t_mark) in enumerate(marks)]
        for ax in axes.ravel()[len(names):]:
            ax.set_visible(False)
        for ax in axes[-1]:
            ax.set_xlabel(axis_label("t", "s"))
        fig.suptitle(title or self.meta.get("title") or f"{', '.join(names)} against time",
                     fontsize=9)
        if mark_lines:                # under the title: the legend of the prescribed times
            h = fig.get_figheight()
            fig.legend(handles=mark_lines, loc="upper center", ncol=len(mark_lines), fontsize=7,
                       frameon=False, bbox_to_anchor=(0.5, 1.0 - 0.25 / h),
                       title="prescribed times", title_fontsize=7)
            fig.tight_layout(rect=(0, 0, 1, 1.0 - 0.7 / h))
        else:
            fig.tight_layout()
        return fig

    def summary(self) -> str:
        """A few lines: what ran, how long, the prescribed times, the final values."""
        m = self.meta
        lines = [m.get("title", "result")]
        facts = [f"t = {self.t[0]:g}..{self.t[-1]:g} s" if self.t.size else "no rows"]
        if "dt" in m:
            facts.append(f"dt = {m['dt']:g} s")
        if "steps" in m:
            facts.append(f"{m['steps']} communication steps ({1e6 * m.get('loop_s', 0.0) / max(m['steps'], 1):.1f} "
                         "us/step)")
        facts.append(f"{self.t.size} rows")
        if "wall_s" in m:
            facts.append(f"{m['wall_s']:.1f} s wall")
        if m.get("backend"):
            facts.append(f"backend {m['backend']}")
        lines.append("  " + ", ".join(facts))
        if m.get("design"):
            lines.append("  " + ", ".join(f"{k} = {v:.6g}" + (" s" if k.startswith("T") else "")
                                          for k, v in m["design"].items()))
        if m.get("settle"):
            check = m.get("settle_check") or {}
            times = "; ".join(f"{k} from {v:.6g} s" for k, v in m["settle"].items())
            if check.get("status") in ("met", "late", "missed"):
                lines.append(f"  prescribed times {check['text']}")
                lines.append(f"    design: {times}")
            else:
                why = check.get("text", "not checked")
                caveat = "; not guaranteed, see the note" if m.get("notes") else ""
                lines.append(f"  prescribed times (design, {why}{caveat}): {times}")
        lines += [f"  note: {n}" for n in m.get("notes", [])]
        for name, v in self.columns.items():
            lines.append(f"  {name}(end) = {np.array2string(np.asarray(v[-1]), precision=6)}")
        return "\n".join(lines)
