"""One HTML page to read from a results folder: questions, answers with intervals, figures.

:func:`build_report` walks a results folder (one experiment's output, or a
folder of several) and writes ``report.html`` at its top. Every folder with a
``findings.json`` (written by :func:`experiments.exp_common.write_findings`)
is one section, in the order of the experiments' titles, reached from a table
of contents (a ``<nav>`` element at the top):

1. the question the experiment answers;
2. the answer: every finding's text, each with its estimate, 95% interval, n
   and method; findings that are not results (smoke runs, no completions)
   are set apart and say so;
3. the figures the experiment names, as ``<img>`` elements whose ``src`` is
   the PNG's path relative to the page;
4. the data files and the sweep configs, as links (never pasted).

Folders that hold results but no ``findings.json`` (a plain sweep) are
listed at the end as links. The page has no scripts and no external URL, so
it reads offline next to its files; it is a few tens of kilobytes, and
:func:`report_size` gives its size with the figures it shows.
"""

from __future__ import annotations

import datetime as _dt
import html
import json
import os
import re
from pathlib import Path

from experiments.errors import ConfigError

SKIP_DIRS = {"parts", "__pycache__"}
RESULT_SUFFIXES = {".png", ".gif", ".csv", ".parquet", ".json", ".toml"}
MAX_BYTES = 3 * 1024 * 1024
"""Most bytes the page and the figures it shows may take together."""
STYLE = """
body{font-family:system-ui,sans-serif;max-width:1000px;margin:2em auto;padding:0 1em;color:#222;
line-height:1.45}
h1{border-bottom:2px solid #444}h2{border-bottom:1px solid #bbb;margin-top:2.5em}
nav{background:#f6f6f2;border:1px solid #ddd;padding:.5em 1.5em;margin:1em 0}
nav ol{margin:.3em 0}.question{font-style:italic}
figure{margin:1em 0}img{max-width:100%;border:1px solid #ddd}
figcaption,.note{font-size:12px;color:#555}
ul.findings li{margin:.35em 0}.method{font-size:11px;color:#777}
.not-result{color:#8a5a00}.smoke{background:#fff4d6;border:1px solid #e0c060;padding:.4em .8em}
ul.files{columns:2;font-size:13px}
"""


def slug(text: str) -> str:
    """An HTML id from a title (``"Experiment 1: x"`` -> ``"experiment-1-x"``)."""
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "section"


def _rel(path: Path, root: Path) -> str:
    return Path(os.path.relpath(path, root)).as_posix()


def _link(path: Path, root: Path) -> str:
    rel = _rel(path, root)
    return f"<a href='{html.escape(rel)}'>{html.escape(rel)}</a>"


def _finding_html(item: dict) -> str:
    if not isinstance(item, dict):  # findings.json of an older layout: a sentence
        return f"<li>{html.escape(str(item))}</li>"
    ok = item.get("status") == "ok"
    cls = "" if ok else " class='not-result'"
    mark = "" if ok else f"<b>[{html.escape(str(item.get('status')))}]</b> "
    method = html.escape(str(item.get("method", "")))
    return (f"<li{cls}>{mark}{html.escape(str(item.get('text', '')))}"
            f"<br><span class='method'>{method}</span></li>")


def _files(folder: Path, data: dict, key: str) -> list[Path]:
    """The files a findings.json names under ``key`` that the folder holds (others ignored)."""
    names = data.get(key)
    if not isinstance(names, list):
        return []
    return [folder / n for n in names if isinstance(n, str) and (folder / n).is_file()]


def _experiment_html(folder: Path, root: Path, data: dict, anchor: str) -> str:
    title = str(data.get("title") or _rel(folder, root))
    out = [f"<section id='{anchor}'><h2>{html.escape(title)}</h2>"]
    if data.get("question"):
        out.append(f"<p class='question'>{html.escape(str(data['question']))}</p>")
    if data.get("settings"):
        out.append(f"<p class='note'>settings: {html.escape(str(data['settings']))}; "
                   f"folder {html.escape(_rel(folder, root))}/</p>")
    if data.get("smoke"):
        out.append("<p class='smoke'>Small settings: a smoke test of the code path. "
                   "Nothing below is a result.</p>")
    findings = data.get("findings") if isinstance(data.get("findings"), list) else []
    results = [f for f in findings if isinstance(f, dict) and f.get("status") == "ok"]
    others = [f for f in findings if f not in results]
    out.append("<h3>Answer</h3>")
    if results:
        out.append("<ul class='findings'>" + "".join(map(_finding_html, results)) + "</ul>")
    else:
        out.append("<p class='note'>No finding of this run is a result.</p>")
    if others:
        out.append("<h4>Not results</h4><ul class='findings'>"
                   + "".join(map(_finding_html, others)) + "</ul>")
    figures = [p for p in _files(folder, data, "figures") if p.suffix.lower() == ".png"]
    if figures:
        out.append("<h3>Figures</h3>")
        for path in figures:
            rel = html.escape(_rel(path, root))
            out.append(f"<figure><img alt='{html.escape(path.stem)}' src='{rel}'>"
                       f"<figcaption>{rel}</figcaption></figure>")
    for heading, key in (("Data", "data"), ("Configs", "configs")):
        files = _files(folder, data, key)
        if files:
            out.append(f"<h3>{heading}</h3><ul class='files'>"
                       + "".join(f"<li>{_link(p, root)}</li>" for p in files) + "</ul>")
    out.append("</section>")
    return "\n".join(out)


def _read_findings(path: Path) -> dict:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as err:
        raise ConfigError(f"{str(path)!r} is not a readable findings.json ({err}); "
                          "valid: the JSON an experiment writes") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{str(path)!r} does not hold a JSON object; valid: the JSON an "
                          "experiment writes")
    return data


def _order(title: str) -> tuple[int, str]:
    match = re.match(r"\s*Experiment\s+(\d+)", title)
    return (int(match.group(1)) if match else 10**6, title)


def build_report(results_dir: str | Path) -> Path:
    """Write ``report.html`` for a results folder and return its path.

    Args:
        results_dir: A folder of experiment or sweep results (searched
            recursively; sweep ``parts/`` are skipped).

    Returns:
        The path of the page (inside ``results_dir``).

    Raises:
        ConfigError: If the folder does not exist, holds no results, or a
            ``findings.json`` is unreadable.
    """
    root = Path(results_dir)
    if not root.is_dir():
        raise ConfigError(f"results folder {str(root)!r} does not exist")
    experiments, loose = [], []
    for folder, dirs, files in os.walk(root):
        dirs[:] = sorted(d for d in dirs if d not in SKIP_DIRS and not d.startswith("."))
        here = Path(folder)
        if "findings.json" in files:
            data = _read_findings(here / "findings.json")
            experiments.append((_order(str(data.get("title", ""))), here, data))
            continue
        if not any((p / "findings.json").exists()
                   for p in here.parents if p.is_relative_to(root)):
            shown = sorted(here / f for f in files
                           if Path(f).suffix in RESULT_SUFFIXES and f != "report.html")
            if shown:
                loose.append((here, shown))
    if not experiments and not loose:
        raise ConfigError(f"results folder {str(root)!r} holds no figures, tables or findings")
    experiments.sort(key=lambda e: (e[0], str(e[1])))
    sections, toc, used = [], [], set()
    for _key, folder, data in experiments:
        title = str(data.get("title") or _rel(folder, root))
        anchor = slug(title)
        while anchor in used:
            anchor += "-x"
        used.add(anchor)
        smoke = " (smoke test)" if data.get("smoke") else ""
        toc.append(f"<li><a href='#{anchor}'>{html.escape(title)}</a>{smoke}</li>")
        sections.append(_experiment_html(folder, root, data, anchor))
    if loose:
        toc.append("<li><a href='#other-results'>Other results (files)</a></li>")
        items = []
        for folder, files in loose:
            items.append(f"<h3>{html.escape(_rel(folder, root))}/</h3><ul class='files'>"
                         + "".join(f"<li>{_link(p, root)}</li>" for p in files) + "</ul>")
        sections.append("<section id='other-results'><h2>Other results (files)</h2>"
                        + "".join(items) + "</section>")
    stamp = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    page = (f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
            f"<title>swarm-assembly: {html.escape(root.name)}</title><style>{STYLE}</style>"
            f"</head><body><h1>swarm-assembly results: {html.escape(root.name)}</h1>"
            f"<p class='note'>built {stamp}. Every finding gives its estimate, its 95% "
            "interval, the number of replicates n behind it and the method; figures and data "
            "are the files beside this page.</p>"
            f"<nav><b>Contents</b><ol>{''.join(toc)}</ol></nav>"
            + "\n".join(sections) + "</body></html>\n")
    out = root / "report.html"
    tmp = out.with_name(".report.html.tmp")
    tmp.write_text(page, encoding="utf-8")
    os.replace(tmp, out)
    return out


def report_size(page: str | Path) -> int:
    """Bytes of a report page plus every image it shows."""
    page = Path(page)
    text = page.read_text(encoding="utf-8")
    total = page.stat().st_size
    for src in set(re.findall(r"<img[^>]*\bsrc='([^']+)'", text)):
        path = page.parent / html.unescape(src)
        if path.is_file():
            total += path.stat().st_size
    return total
