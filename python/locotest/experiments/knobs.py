"""Engine-knob sensitivity: which engine setting moves the walk most, on each engine.

Each engine's physically comparable knobs (friction, contact softness, restitution, solver iterations, the
time step and the engine's own main solver settings: :data:`KNOB_TABLE`, used where the engine declares the
option, ``locotest.engine_options``) are varied over stated ranges, and three outputs are read from the walk:

- ``distance``: the study's motion distance to the engine's own default walk (all links, gait steps
  ``first_step`` .. ``first_step + steps - 1``, divided by the height); NaN for a walk that falls first;
- ``speed``: the reached speed, root displacement along +z from ``speed_from`` s to the end of the walk (or
  its fall) over that time;
- ``fell``: 1 when the walk falls (or blows up) within ``seconds``, else 0.

Two analyses share those walks' definitions:

- *one at a time* (OAT): each knob alone at the low and the high end of its range. ``low`` and ``high`` are
  the outputs there, beside the default walk's; the speed's *elasticity* is the arc elasticity
  d ln(speed) / d ln(knob) between the two ends for a knob on a log scale, and (d speed / d knob) x
  (knob / speed) at the default for a linear one (NaN where a walk fell or the default is 0);
- *variance-based* (Sobol, SALib): Saltelli's sampling of all the knobs at once (``n`` base samples, so
  ``n (k + 2)`` walks for k knobs, uniform on each range in the knob's own scale, integers rounded), first
  order ``S1`` and total ``ST`` indices with 95 % bootstrap intervals. A fallen walk has no distance: it
  enters the distance's analysis with the largest distance of the sample's walks that did not fall (falling
  is as far as a walk gets); its speed is the one it reached (0 for a walk that fell before ``speed_from``).

A measure that cannot be computed is NaN, never 0: a distance of walks too short for the compared gait steps
(the default ``first_step=4, steps=6`` needs gait step 10, about 6 s of walk), and the Sobol indices of an
output that is NaN for a walk that did not fall. The reason is in ``attrs["not_computed"]`` (per engine and
output) of every returned frame; tables show NaN as "–", and :func:`tornado_figure` leaves a gap and writes
the reason in the panel. An output that is the same for every walk (no walk fell, say) has indices 0: no knob
moves it.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable, Sequence

import numpy as np
import pandas as pd

from .. import analysis, engine_options, engines as available_engines
from .jobs import run_walk, walk_config
from .runner import Sweep

OUTPUTS = ("distance", "speed", "fell")
# the start of the reached speed (s): sensitivity's default speed_from; a walk must last a second beyond it
SPEED_FROM = 2.0


@dataclasses.dataclass(frozen=True)
class Knob:
    """One engine setting over a stated range.

    Args:
        name: the engine option (``World(engine, **{name: value})``), or ``dt`` for the time step.
        low, high: the range; default: the value the engine's default walk has (inside the range).
        scale: ``log`` (sampled uniformly in log) or ``linear``.
        integer: round to an integer (solver iterations).
        what: what it is, for the tables.
    """
    name: str
    low: float
    high: float
    default: float
    scale: str = "log"
    integer: bool = False
    what: str = ""

    def __post_init__(self):
        if not (self.low < self.high) or not (self.low <= self.default <= self.high):
            raise ValueError(f"knob {self.name}: needs low < high and the default inside, got "
                             f"{self.low}, {self.high}, default {self.default}")
        if self.scale not in ("log", "linear"):
            raise ValueError(f"knob {self.name}: scale must be 'log' or 'linear', got {self.scale!r}")
        if self.scale == "log" and self.low <= 0:
            raise ValueError(f"knob {self.name}: a log scale needs low > 0, got {self.low}")

    def value(self, u: float) -> float:
        """The knob's value at u in [0, 1] of its range (in its own scale)."""
        if self.scale == "log":
            v = math.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low)))
        else:
            v = self.low + u * (self.high - self.low)
        return float(round(v)) if self.integer else float(v)


# knobs by option name; an engine gets those it declares (dt always). Defaults where the option's own is
# "the character's" (< 0): the shipped characters' values (feet friction 0.8 against the ground's 2.5,
# restitution 0.35, soft contact ERP 0.2 and CFM 1e-5)
KNOB_TABLE: dict[str, dict[str, Any]] = {
    "dt": dict(low=0.00025, high=0.001, default=0.0005, what="time step (s)"),
    "friction": dict(low=0.4, high=1.6, default=0.8, what="Coulomb friction"),
    "restitution": dict(low=0.0, high=0.7, default=0.35, scale="linear", what="restitution"),
    "iterations": dict(factor=4.0, integer=True, what="solver iterations"),
    "erp": dict(low=0.1, high=0.4, default=0.2, what="joint error reduction (ERP)"),
    "cfm": dict(low=1e-12, high=1e-8, default=1e-10, only=("ode", "ode-quick"), what="joint CFM (softness)"),
    "contact_erp": dict(low=0.1, high=0.4, default=0.2, what="contact ERP (stiffness)"),
    "contact_cfm": dict(low=1e-6, high=1e-4, default=1e-5, what="contact CFM (softness)"),
    "contact_surface_layer": dict(low=0.0005, high=0.002, default=0.001, what="contact surface layer (m)"),
    "contact_error_allowance": dict(low=0.0005, high=0.002, default=0.001, what="contact error allowance (m)"),
    "linear_slop": dict(low=0.0005, high=0.002, default=0.001, what="allowed penetration (m)"),
    "contact_mass": dict(low=2.5, high=10.0, default=5.0, what="contact reference mass (kg, softness)"),
    "sor_w": dict(low=1.0, high=1.6, default=1.3, scale="linear", what="SOR factor"),
    "warmstarting_factor": dict(low=0.5, high=1.0, default=0.85, scale="linear", what="warm-start share"),
    "tolerance": dict(low=1e-12, high=1e-6, default=1e-10, what="solver tolerance"),
    # PhysX's own: its solver's iterations per body, the distance at which contacts start, how fast contacts
    # push shapes apart
    "position_iterations": dict(factor=4.0, integer=True, what="solver position iterations"),
    "velocity_iterations": dict(factor=4.0, integer=True, what="solver velocity iterations"),
    "contact_offset": dict(low=0.001, high=0.004, default=0.002, what="contact offset (m)"),
    "max_depenetration_velocity": dict(low=0.5, high=2.0, default=1.0, what="largest depenetration speed (m/s)"),
}


def engine_knobs(engine: str) -> list[Knob]:
    """The knobs of ``engine``: the time step, then every :data:`KNOB_TABLE` option it declares."""
    declared = {o["name"]: o for o in engine_options(engine)}
    out = []
    for name, spec in KNOB_TABLE.items():
        if name != "dt" and name not in declared:
            continue
        if "only" in spec and engine not in spec["only"]:
            continue
        spec = {k: v for k, v in spec.items() if k != "only"}
        if "factor" in spec:
            d = float(declared[name]["default"])
            f = spec.pop("factor")
            spec.update(low=max(1.0, round(d / f)), high=round(d * f), default=d)
        out.append(Knob(name=name, **spec))
    return out


def _walk_job(engine, character, style, seconds, values: dict[str, float]) -> dict:
    values = dict(values)
    dt = values.pop("dt", 0.0005)
    # an integer knob (solver iterations) goes to its engine as an int: its option takes integers only
    opts = {k: (int(v) if KNOB_TABLE.get(k, {}).get("integer") and float(v).is_integer() else v)
            for k, v in values.items()}
    return walk_config(engine, character, style, seconds, dt=dt, options=opts)


def reached_speed(result: dict, speed_from: float = 2.0) -> float:
    """Root displacement along +z from ``speed_from`` s to the end of the walk (or its fall), over the time
    (NaN when the walk ended before ``speed_from``)."""
    rec = result["recording"]
    t = np.asarray(rec["time"])
    z = np.asarray(rec["root_position"])[:, 2]
    end = result["fall_time"] if result.get("fall_time") is not None else t[-1]
    keep = (t >= speed_from) & (t <= end)
    if keep.sum() < 2:
        return float("nan")
    return float((z[keep][-1] - z[keep][0]) / (t[keep][-1] - t[keep][0]))


def walk_outputs(result: dict, reference: dict, first_step: int, steps: int, speed_from: float) -> dict:
    """The three outputs of a knob walk against the engine's default walk."""
    fell = bool(result["fell"])
    d = float("nan")
    if not fell and not reference["fell"]:
        try:
            d = analysis.motion_distance(result["recording"], reference["recording"], first_step=first_step,
                                         steps=steps, height=reference["height"])
        except ValueError:
            d = float("nan")
    return dict(distance=d, speed=reached_speed(result, speed_from), fell=float(fell))


def _fill(y: np.ndarray, name: str, fell: np.ndarray | None = None) -> np.ndarray:
    """The output as Sobol's analysis takes it: a fallen walk's missing distance is the largest distance of
    the walks that did not fall, its missing speed 0 (it reached none). Without ``fell`` every NaN counts as
    a fall. What stays NaN (a walk that did not fall, yet has no value) leaves the indices NaN."""
    y = np.asarray(y, dtype=float).copy()
    bad = ~np.isfinite(y)
    if fell is not None:
        bad &= np.asarray(fell, dtype=float) > 0
    if bad.any():
        finite = y[np.isfinite(y)]
        if name == "distance":
            y[bad] = finite.max() if finite.size else np.nan
        else:
            y[bad] = 0.0
    return y


def _elasticity(k: Knob, lo: float, hi: float, y0: float) -> float:
    if not all(np.isfinite(v) for v in (lo, hi, y0)):
        return float("nan")
    if k.scale == "log":
        if lo <= 0 or hi <= 0:
            return float("nan")
        return float((math.log(hi) - math.log(lo)) / (math.log(k.high) - math.log(k.low)))
    if y0 == 0 or k.default == 0:
        return float("nan")
    return float((hi - lo) / (k.high - k.low) * k.default / y0)


def sobol_analysis(knobs: Sequence[Knob], y: dict[str, np.ndarray], seed: int = 0) -> pd.DataFrame:
    """S1 and ST (and their 95 % intervals) of each output over the knobs, from Saltelli-sampled outputs."""
    from SALib.analyze import sobol
    problem = dict(num_vars=len(knobs), names=[k.name for k in knobs], bounds=[[0.0, 1.0]] * len(knobs))
    rows = {k.name: dict(knob=k.name) for k in knobs}
    fell = y.get("fell")
    for name, values in y.items():
        values = _fill(values, name, fell if name != "fell" else None)
        if not np.isfinite(values).all():
            # an output some walk could not give (not a fall): its indices cannot be computed
            for k in knobs:
                rows[k.name].update({f"S1_{name}": np.nan, f"S1_{name}_conf": np.nan, f"ST_{name}": np.nan,
                                     f"ST_{name}_conf": np.nan})
            continue
        if np.ptp(values) == 0:
            for k in knobs:
                rows[k.name].update({f"S1_{name}": 0.0, f"S1_{name}_conf": 0.0, f"ST_{name}": 0.0,
                                     f"ST_{name}_conf": 0.0})
            continue
        # SALib seeds its bootstrap only for a seed that is true: 0 would draw the intervals unseeded, so that
        # the same walks gave other half-widths on every run; seed s reaches it as s + 1
        si = sobol.analyze(problem, values, calc_second_order=False, conf_level=0.95, seed=int(seed) + 1)
        for i, k in enumerate(knobs):
            rows[k.name].update({f"S1_{name}": float(si["S1"][i]), f"S1_{name}_conf": float(si["S1_conf"][i]),
                                 f"ST_{name}": float(si["ST"][i]), f"ST_{name}_conf": float(si["ST_conf"][i])})
    return pd.DataFrame(list(rows.values()))


def sobol_samples(knobs: Sequence[Knob], n: int, seed: int = 0) -> np.ndarray:
    """Saltelli's sample (n (k + 2) rows, no second order) of the knobs' unit ranges, as knob values."""
    from SALib.sample import sobol as sobol_sample
    problem = dict(num_vars=len(knobs), names=[k.name for k in knobs], bounds=[[0.0, 1.0]] * len(knobs))
    u = sobol_sample.sample(problem, n, calc_second_order=False, scramble=True, seed=seed)
    return np.array([[k.value(x) for k, x in zip(knobs, row)] for row in u])


def sensitivity(character: str = "instant", engines: Sequence[str] | None = None, style: str = "normal",
                seconds: float = 8.0, n: int = 16, seed: int = 0, first_step: int = 4, steps: int = 6,
                speed_from: float = SPEED_FROM, knobs: dict[str, Sequence[Knob]] | None = None,
                model: Callable[[dict], dict] | None = None, sweep: Sweep | None = None) -> dict[str, pd.DataFrame]:
    """OAT and Sobol analyses of each engine's knobs (see the module).

    Args:
        n: Sobol base samples (a power of 2): n (k + 2) walks per engine with k knobs.
        first_step, steps: the gait steps the distance compares; speed_from: start of the reached speed (s).
        knobs: per engine, the knobs (default :func:`engine_knobs`).
        model: replaces the walk: a function of a job ``{"engine", "values": {knob: value}}`` that returns
            the outputs as a dict (for testing the analysis on a model with known indices).

    Returns:
        ``oat``: one row per engine and knob (range, the outputs at the default, low and high ends, the
        speed's elasticity); ``sobol``: one row per engine and knob (S1, ST and intervals per output);
        ``ranking``: both joined, sorted within each engine by the distance's total index (or the first
        output's; where that is NaN for every knob, by the next output's: ``attrs["ranked_by"]`` says by which,
        per engine); ``samples``: every Sobol run (knob values and outputs). ``attrs["not_computed"]``:
        per engine, the outputs that could not be computed and why (e.g. walks too short for the compared
        steps); their values and indices are NaN.

    Raises:
        ValueError: for n not a power of 2 or under 2, or seconds under ``speed_from + 1``.
    """
    if not isinstance(n, (int, np.integer)) or n < 2 or n & (n - 1):
        raise ValueError(f"sensitivity: n must be a power of 2 >= 2, got {n!r}")
    if model is None and seconds < speed_from + 1.0:
        raise ValueError(f"sensitivity: seconds must be at least speed_from + 1 = {speed_from + 1.0}, got {seconds!r}")
    engines = list(engines) if engines is not None else available_engines()
    sweep = sweep if sweep is not None else Sweep()
    knobs = {e: list(knobs[e]) if knobs is not None else engine_knobs(e) for e in engines}

    # every run of every engine in one sweep: the default, OAT ends, then the Sobol sample
    plan: list[tuple[str, str, str, dict[str, float]]] = []
    for e in engines:
        ks = knobs[e]
        defaults = {k.name: k.default for k in ks}
        plan.append((e, "default", "", {}))
        for k in ks:
            plan.append((e, "low", k.name, {k.name: k.value(0.0)}))
            plan.append((e, "high", k.name, {k.name: k.value(1.0)}))
        for row in sobol_samples(ks, int(n), seed):
            plan.append((e, "sobol", "", dict(defaults, **{k.name: float(v) for k, v in zip(ks, row)})))
    if model is None:
        jobs = [_walk_job(e, character, style, seconds, vals) for e, _, _, vals in plan]
        results = sweep.run(run_walk, jobs, "knob walks")
        refs = {e: r for (e, kind, _, _), r in zip(plan, results) if kind == "default"}
        outs = [walk_outputs(r, refs[e], first_step, steps, speed_from) for (e, _, _, _), r in zip(plan, results)]
        not_computed = {e: _why_no_distance(ref, first_step, steps) for e, ref in refs.items()}
    else:
        # a model sees every knob: the defaults, then the values the run sets
        jobs = [dict(engine=e, values=dict({k.name: k.default for k in knobs[e]}, **vals)) for e, _, _, vals in plan]
        outs = sweep.run(model, jobs, "knob model")
        not_computed = {e: {} for e in engines}
    names = list(outs[0].keys()) if outs else list(OUTPUTS)

    oat_rows, sobol_rows, samples = [], [], []
    for e in engines:
        ks = knobs[e]
        mine = [(kind, kn, vals, o) for (pe, kind, kn, vals), o in zip(plan, outs) if pe == e]
        base = next(o for kind, _, _, o in mine if kind == "default")
        for k in ks:
            lo = next(o for kind, kn, _, o in mine if kind == "low" and kn == k.name)
            hi = next(o for kind, kn, _, o in mine if kind == "high" and kn == k.name)
            row = dict(engine=e, knob=k.name, what=k.what, low_value=k.value(0.0), default_value=k.default,
                       high_value=k.value(1.0), scale=k.scale)
            for m in names:
                row[f"{m}_default"], row[f"{m}_low"], row[f"{m}_high"] = base[m], lo[m], hi[m]
            if "speed" in names:
                row["elasticity_speed"] = _elasticity(k, lo["speed"], hi["speed"], base["speed"])
            oat_rows.append(row)
        sob = [(vals, o) for kind, _, vals, o in mine if kind == "sobol"]
        for vals, o in sob:
            samples.append(dict(engine=e, **{f"knob.{k}": v for k, v in vals.items()}, **o))
        y = {m: np.array([o[m] for _, o in sob], dtype=float) for m in names}
        s = sobol_analysis(ks, y, seed)
        s.insert(0, "engine", e)
        sobol_rows.append(s)
        for m in names:
            if f"ST_{m}" in s and s[f"ST_{m}"].isna().all() and m not in not_computed[e]:
                missing = int(sum(1 for _, o in sob if not np.isfinite(o[m]) and not o.get("fell")))
                not_computed[e][m] = (f"{missing} of {len(sob)} Sobol walks that did not fall have no {m}"
                                      if missing else f"no Sobol walk has a {m}")
    oat = pd.DataFrame(oat_rows)
    sob = pd.concat(sobol_rows, ignore_index=True) if sobol_rows else pd.DataFrame()
    order = ["distance"] + [m for m in names if m != "distance"] if "distance" in names else list(names)
    ranking = oat.merge(sob, on=["engine", "knob"], how="left")
    ranked_by, parts = {}, []
    for e in engines:
        g = ranking[ranking["engine"] == e]
        # the first output whose total index was computed for some knob ranks the knobs (NaN ones last)
        key = next((f"ST_{m}" for m in order if f"ST_{m}" in g and g[f"ST_{m}"].notna().any()), f"ST_{order[0]}")
        ranked_by[e] = key
        g = g.assign(rank=g[key].rank(ascending=False, method="first", na_option="bottom").astype(int)
                     if key in g else np.arange(1, len(g) + 1))
        parts.append(g.sort_values("rank"))
    ranking = pd.concat(parts, ignore_index=True) if parts else ranking.assign(rank=pd.Series(dtype=int))
    out = dict(oat=oat, sobol=sob, ranking=ranking, samples=pd.DataFrame(samples))
    for df in out.values():
        df.attrs.update(n=int(n), seed=int(seed), seconds=float(seconds), first_step=first_step, steps=steps,
                        speed_from=speed_from, character=character, style=style,
                        not_computed={e: dict(v) for e, v in not_computed.items()}, ranked_by=dict(ranked_by))
    return out


def _why_no_distance(reference: dict, first_step: int, steps: int) -> dict[str, str]:
    """{"distance": why} when the engine's default walk cannot give the distance (it fell, or it is too short
    for the compared steps), else {}."""
    if reference["fell"]:
        return dict(distance=f"the default walk fell (at {reference.get('fall_time') or float('nan'):.2f} s), "
                    "so no walk has a distance to it")
    try:
        analysis.motion_distance(reference["recording"], reference["recording"], first_step=first_step,
                                 steps=steps, height=reference["height"])
    except ValueError as e:
        why = str(e).split(": ", 1)[-1]
        return dict(distance=why.replace("the recording", "the default walk", 1))
    return {}


def ranking_table(ranking: pd.DataFrame, engine: str) -> pd.DataFrame:
    """One engine's ranking, compact: knob, range, ST and S1 of each output, OAT ends, the speed's elasticity."""
    g = ranking[ranking["engine"] == engine]
    cols = ["rank", "knob", "low_value", "default_value", "high_value"]
    for m in OUTPUTS:
        # the total index with its 95 % half-width (SALib's bootstrap): with few base samples it is wide
        for c in (f"ST_{m}", f"ST_{m}_conf", f"S1_{m}"):
            if c in g:
                cols.append(c)
    for c in ("distance_low", "distance_high", "speed_low", "speed_high", "fell_low", "fell_high", "elasticity_speed"):
        if c in g:
            cols.append(c)
    return g[cols].reset_index(drop=True)


def tornado_figure(oat: pd.DataFrame, engine: str, outputs: Sequence[str] = ("distance", "speed"),
                   not_computed: dict[str, str] | None = None):
    """One engine's tornado charts: per output, each knob's change from the default walk at the low (left
    colour) and the high end (right colour) of its range, the largest change on top; a cross marks an end
    whose walk fell. An end without a value (NaN) is a gap with a dash, never a bar of 0; a panel with no
    value at all says why (``not_computed``: output -> reason, default ``oat.attrs["not_computed"][engine]``)."""
    from ..plotting import _plt
    plt = _plt()
    if not_computed is None:
        not_computed = dict(oat.attrs.get("not_computed", {}).get(engine, {}))
    g = oat[oat["engine"] == engine]
    fig, axes = plt.subplots(1, len(outputs), figsize=(5.2 * len(outputs), 0.45 * len(g) + 1.6), squeeze=False)
    for ax, m in zip(axes[0], outputs):
        lo = (g[f"{m}_low"] - g[f"{m}_default"]).to_numpy(dtype=float)
        hi = (g[f"{m}_high"] - g[f"{m}_default"]).to_numpy(dtype=float)
        size = np.nanmax(np.abs(np.vstack([lo, hi])), axis=0, initial=0.0) if len(g) else np.zeros(0)
        order = np.argsort(np.nan_to_num(size, nan=-1.0))
        names = g["knob"].to_numpy()[order]
        y = np.arange(len(order))
        empty = not (np.isfinite(lo).any() or np.isfinite(hi).any())
        for values, dy, colour, label in ((lo, -0.18, "C0", "low end"), (hi, 0.18, "C3", "high end")):
            v = values[order]
            known = np.isfinite(v)
            ax.barh(y[known] + dy, v[known], height=0.36, color=colour, label=label)
            for yy in ([] if empty else y[~known] + dy):
                # no value: a gap, marked, not a bar of 0
                ax.text(0, yy, "–", ha="center", va="center", color=colour, fontsize=9)
        for yy, i in zip(y, order):
            if "fell_low" in g and g["fell_low"].iloc[i]:
                ax.plot(0, yy - 0.18, "kx")
            if "fell_high" in g and g["fell_high"].iloc[i]:
                ax.plot(0, yy + 0.18, "kx")
        ax.axvline(0, color="k", lw=0.8)
        ax.set_yticks(y)
        ax.set_yticklabels(names)
        ax.set_xlabel(f"{m}: change from the default walk")
        if empty:
            import textwrap
            ax.set_xticks([])
            why = not_computed.get(m, "no walk gave a value")
            ax.text(0.5, 0.5, textwrap.fill(f"{m} not computed: {why}", 48), transform=ax.transAxes, ha="center",
                    va="center", fontsize=8, color="0.25", bbox=dict(boxstyle="round", fc="white", ec="0.7"))
        else:
            ax.legend(fontsize=8, loc="lower right")
    fig.suptitle(f"{engine}: one knob at a time, ends of its range (x: the walk fell; –: no value)")
    fig.tight_layout()
    return fig
