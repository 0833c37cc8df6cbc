"""Write ``paper_figures/REPORT.md`` from the figures' cached records (no computing here).

Layout: the paper's statements against ours (every figure's ``comparisons``), the paper's
figures, what the package adds (figures with no paper label), what accuracy costs (figures whose
meta carries ``report_markdown`` tables), and the errata of ``docs/errata.md``.
A figure's ``meta`` may carry ``level_note`` (what this level cut), ``summary`` (one paragraph
for the report), ``report_markdown`` (extra markdown, e.g. work-precision tables) and
``report_section`` ("costs" puts the figure under "What accuracy costs").

A run restricted to some figures (``reproduce --only NAME``) keeps the other figures of the folder in the
report: :func:`kept_results` finds their stored records (verified, of the report's level), and each is
marked as kept from an earlier run, with when, by which source fingerprint, and whether that record's
key still matches the current source and inputs.
"""

from __future__ import annotations

from pathlib import Path

from wavefamily.figures._framework import read_data

ERRATA = Path(__file__).resolve().parents[2] / "docs" / "errata.md"


def _fmt(x) -> str:
    if isinstance(x, float):
        return f"{x:.6g}"
    return str(x)


def provenance(status: str, record: dict, current: bool | None = None) -> str:
    """One sentence: were this figure's numbers computed in this run, reused, or kept from an earlier
    run (status ``"kept"``: ``--only`` named other figures; ``current``: whether its key matches the
    current source and inputs, None: could not be checked), and if not computed, when, by which source
    fingerprint and on what platform."""
    env = record.get("environment") or {}
    where = (f"{env.get('platform', 'an unrecorded platform')} (Python {env.get('python', '?')}, numpy "
             f"{env.get('numpy', '?')}, scipy {env.get('scipy', '?')})")
    fp = record.get("fingerprint", "unrecorded")
    if status == "computed":
        return (f"**Computed in this run** at {record.get('computed_at', '?')} in {record.get('compute_seconds', 0):.1f} s "
                f"on {where}; source fingerprint `{fp}`; point memos: {record.get('memo_misses', 0)} computed, "
                f"{record.get('memo_hits', 0)} reused from earlier runs of the same source.")
    if status == "kept":
        state = {True: "its key (inputs and source fingerprint) matches the current checkout",
                 False: "**its key does not match the current checkout** (its source or inputs changed since: "
                        "`wavefamily reproduce --only " + str(record.get("name", "NAME")) + "` recomputes it)",
                 None: "whether its key matches the current checkout could not be checked"}[current]
        return (f"**Kept from an earlier run, not part of this run** (`--only` named other figures): computed at "
                f"{record.get('computed_at', '?')} on {where} by source fingerprint `{fp}`, "
                f"at level `{record.get('level')}`; {state}.")
    return (f"**Reused, not recomputed in this run**: computed at {record.get('computed_at', '?')} on {where} by "
            f"source fingerprint `{fp}` (the same source as now: the key matched), at level "
            f"`{record.get('level')}`. `--force` recomputes it.")


def kept_results(out_dir: Path, level: str, ran: list[str]) -> list[dict]:
    """Run records (status ``"kept"``) for the figures of FIGURES not in ``ran`` whose stored record in
    ``out_dir/data`` verifies and is of ``level``, in FIGURES order; each with ``current``: whether the
    record's key equals the key the current source and inputs give (:func:`reproduce.figure_key`)."""
    import importlib

    from wavefamily import store
    from wavefamily.figures import FIGURES, short_name
    from wavefamily.figures.reproduce import figure_key

    out = []
    for module in FIGURES:
        name = short_name(module)
        if name in ran:
            continue
        got = read_data(Path(out_dir) / "data", name)
        if got is None or got[1].get("level") != level:
            continue
        try:
            mod = importlib.import_module(module)
            current = got[1].get("key") == figure_key(name, mod.params(level), store.fingerprint(module))
        except Exception:  # noqa: BLE001 - a module that no longer imports: say so, keep the stored rows
            current = None
        out.append({"name": name, "status": "kept", "current": current})
    return out


def comparison_row(c, origin: str = "this run") -> str:
    unc = "" if c.uncertainty is None else f" ± {_fmt(c.uncertainty)}"
    verdict = {True: "yes", False: "**no**", None: "–"}[c.agrees]
    return f"| {c.statement} | {c.paper} | {_fmt(c.ours)}{unc} | {c.method} | {verdict} | {origin} |"


def _figure_section(name: str, data, record: dict, status: str, current: bool | None = None) -> list[str]:
    label = record.get("paper_label")
    head = f"### {record.get('title', name)}" + (f" (`{label}`)" if label else "")
    out = [head, "", f"![{name}]({name}.png)", "", provenance(status, record, current), ""]
    for key, prefix in (("summary", ""), ("level_note", "*This level:* ")):
        if data.meta.get(key):
            out += [prefix + str(data.meta[key]), ""]
    if data.meta.get("report_markdown"):
        out += [str(data.meta["report_markdown"]).strip(), ""]
    out += [f"Data: `data/{name}__*.csv`; how it was made: `data/{name}.json` "
            f"(level `{record.get('level')}`, package {record.get('package_version')}).", ""]
    return out


def write_report(out_dir: Path, level: str, results: list[dict], seconds: float | None = None) -> Path:
    """Write REPORT.md from the verified records of ``results`` (the run records of run_figures; a
    record of status ``"kept"`` is a figure this run did not touch, see :func:`kept_results`)."""
    from wavefamily import store

    out_dir = Path(out_dir)
    paper, added, costs, failed, rows = [], [], [], [], []
    computed, reused, kept = [], [], []
    for r in results:
        name = r["name"]
        if r["status"] in ("failed", "missing"):
            failed.append(f"- `{name}`: {r['status']}: {r['error']}")
            continue
        data_dir = Path(r["fallback"]) if r.get("fallback") else out_dir / "data"
        got = read_data(data_dir, name)
        if got is None:
            failed.append(f"- `{name}`: its data could not be read back (see the warning naming the file)")
            continue
        data, record = got
        if r["status"] == "computed":
            computed.append(name)
            origin = "this run"
        elif r["status"] == "kept":
            kept.append(name)
            origin = (f"kept from an earlier run ({record.get('computed_at', '?')[:10]}"
                      + ("" if r.get("current") is not False else "; stale: its source changed") + ")")
        else:
            reused.append(name)
            origin = f"reused ({record.get('computed_at', '?')[:10]})"
        rows += [comparison_row(c, origin) for c in data.comparisons]
        if data.meta.get("report_section") == "costs":
            target = costs
        else:
            target = paper if record.get("paper_label") else added
        target.extend(_figure_section(name, data, record, r["status"], r.get("current")))
    env = store.environment()
    took = "" if seconds is None else f" in {seconds:.0f} s"
    lines = [f"# wavefamily: the paper reproduced (level `{level}`)", "",
             f"Written by `wavefamily reproduce` at {store.utc_now()}{took} on {env['platform']} "
             f"(Python {env['python']}, numpy {env['numpy']}, scipy {env['scipy']}, {env['cpus']} CPUs).", ""]
    if reused and not computed:
        lines += [f"**No number here was computed in this run.** All {len(reused)} figures "
                  + ("this run made " if kept else "") + "were reused from the "
                  "store (their sealed records verified, their keys -- inputs and source fingerprint -- matched); "
                  "each figure says when, by which source fingerprint and on what platform it was computed. "
                  "`wavefamily reproduce --force` recomputes everything.", ""]
    elif reused:
        lines += [f"{len(computed)} of {len(computed) + len(reused)} figures were computed in this run on this "
                  f"machine ({', '.join(computed)}); {len(reused)} were reused from the store, computed earlier, "
                  f"possibly on another machine ({', '.join(reused)}): each figure says when, by which source "
                  "fingerprint and on what platform. `wavefamily reproduce --force` recomputes everything.", ""]
    elif computed:
        lines += [("Every figure this run made" if kept else "Every figure here")
                  + " was computed in this run on this machine (each says how many of its point "
                  "memos were reused from earlier runs of the same source; `--force` recomputes those too).", ""]
    if kept:
        stale = [r["name"] for r in results if r["status"] == "kept" and r.get("current") is False]
        lines += [f"This run was restricted to {len(computed) + len(reused)} figure(s) (`--only`); the {len(kept)} "
                  f"other figure(s) of this folder are kept from earlier runs, from their stored records "
                  f"({', '.join(kept)}): each says when and by which source fingerprint it was computed"
                  + (f"; the source of {', '.join(stale)} has changed since (stale)" if stale else "") + ".", ""]
    lines += ["Every verdict (`agrees`) is computed from the numbers of the run that made its figure, against "
              "the tolerance its method column states.", ""]
    if failed:
        lines += ["## Figures not made", ""] + failed + [""]
    if rows:
        lines += ["## The paper's statements against ours", "",
                  "| statement | paper | ours | method | agrees | numbers from |", "|---|---|---|---|---|---|"] + rows + [""]
    if paper:
        lines += ["## The paper's figures", ""] + paper
    if added:
        lines += ["## What wavefamily adds", ""] + added
    if costs:
        lines += ["## What accuracy costs", ""] + costs
    if ERRATA.exists():
        body = ERRATA.read_text().split("\n", 1)[-1].strip()
        lines += ["## Errata found in the paper", "", "(from `docs/errata.md`)", "", body, ""]
    else:  # an installed wheel has no docs/ beside the package: say where the errata are
        lines += ["## Errata found in the paper", "",
                  "Not included: `docs/errata.md` is not beside this installation (the wheel ships the "
                  "package only); it is in the source distribution and on the documentation site.", ""]
    path = out_dir / "REPORT.md"
    store.write_text_atomic(path, "\n".join(lines) + "\n")
    return path
