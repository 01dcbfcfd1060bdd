"""One self-contained, offline HTML page from a results folder.

:func:`build_report` walks a results folder (an experiment's output, a sweep's
output, or a folder of several of them), and writes ``report.html`` beside
them: one section per folder, its findings (``findings.json``) first, then its
figures (PNG and GIF embedded as base64, nothing fetched from the network),
then its tables (CSV and Parquet; long tables are cut to their first rows,
with their size stated). The page has no scripts and no external links.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import json
import os
from pathlib import Path

import pandas as pd

from experiments.errors import ConfigError

MAX_ROWS = 40
IMAGE_TYPES = {".png": "image/png", ".gif": "image/gif"}
TABLE_TYPES = (".csv", ".parquet")
SKIP_DIRS = {"parts", "__pycache__"}
STYLE = """
body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
h1{border-bottom:2px solid #444}h2{border-bottom:1px solid #bbb;margin-top:2em}
table{border-collapse:collapse;font-size:12px;margin:.5em 0 1.5em}
td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}th{background:#f0f0f0}
figure{margin:1em 0}img{max-width:100%;border:1px solid #ddd}
figcaption{font-size:12px;color:#555}.note{font-size:12px;color:#666}
ul.findings li{margin:.3em 0}
"""


def _table_html(path: Path) -> str:
    frame = pd.read_csv(path) if path.suffix == ".csv" else pd.read_parquet(path)
    note = f"{len(frame)} rows × {len(frame.columns)} columns"
    if len(frame) > MAX_ROWS:
        note += f"; first {MAX_ROWS} shown"
        frame = frame.head(MAX_ROWS)
    body = frame.to_html(index=False, float_format=lambda v: f"{v:.4g}", na_rep="",
                         border=0, escape=True)
    return f"<h4>{html.escape(path.name)}</h4><p class='note'>{note}</p>{body}"


def _image_html(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    mime = IMAGE_TYPES[path.suffix.lower()]
    return (f"<figure><img alt='{html.escape(path.stem)}' src='data:{mime};base64,{data}'>"
            f"<figcaption>{html.escape(path.name)}</figcaption></figure>")


def _findings_html(path: Path) -> str:
    data = json.loads(path.read_text(encoding="utf-8"))
    parts = []
    if data.get("title"):
        parts.append(f"<p><b>{html.escape(str(data['title']))}</b></p>")
    if data.get("settings"):
        parts.append(f"<p class='note'>settings: {html.escape(str(data['settings']))}</p>")
    items = "".join(f"<li>{html.escape(str(s))}</li>" for s in data.get("findings", []))
    if items:
        parts.append(f"<ul class='findings'>{items}</ul>")
    metrics = data.get("metrics")
    if isinstance(metrics, dict) and metrics:
        rows = "".join(f"<tr><th>{html.escape(str(k))}</th><td>{html.escape(_fmt(v))}</td></tr>"
                       for k, v in metrics.items())
        parts.append(f"<table>{rows}</table>")
    return "".join(parts)


def _fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return json.dumps(value) if isinstance(value, list | dict) else str(value)


def _section(folder: Path, root: Path) -> str:
    files = sorted(p for p in folder.iterdir() if p.is_file())
    if not files:
        return ""
    title = "." if folder == root else str(folder.relative_to(root))
    out = [f"<h2>{html.escape(title)}</h2>"]
    findings = folder / "findings.json"
    if findings.exists():
        out.append(_findings_html(findings))
    for path in files:
        if path.suffix.lower() in IMAGE_TYPES:
            out.append(_image_html(path))
    for name in ("summary.json", "sweep.json"):
        path = folder / name
        if path.exists():
            text = path.read_text(encoding="utf-8")
            out.append(f"<h4>{name}</h4><pre class='note'>{html.escape(text[:4000])}</pre>")
    for path in files:
        if path.suffix in TABLE_TYPES:
            try:
                out.append(_table_html(path))
            except (OSError, ValueError) as err:
                out.append(f"<p class='note'>{html.escape(path.name)}: unreadable ({err})</p>")
    return "\n".join(out) if len(out) > 1 else ""


def _order_key(folder: Path, root: Path) -> tuple[str, str]:
    """Sort sections by the title of the nearest ``findings.json`` above (Experiment 1, 2...)."""
    for parent in (folder, *folder.parents):
        findings = parent / "findings.json"
        if findings.exists():
            try:
                title = str(json.loads(findings.read_text(encoding="utf-8")).get("title", ""))
            except ValueError:
                title = ""
            return title, str(folder.relative_to(root))
        if parent == root:
            break
    return "", str(folder.relative_to(root))


def build_report(results_dir: str | Path) -> Path:
    """Write ``report.html`` for a results folder and return its path.

    Args:
        results_dir: A folder of experiment or sweep results (searched recursively;
            sweep ``parts/`` are skipped).

    Returns:
        The path of the HTML page (inside ``results_dir``).

    Raises:
        ConfigError: If the folder does not exist or holds no figures or tables.
    """
    root = Path(results_dir)
    if not root.is_dir():
        raise ConfigError(f"results folder {str(root)!r} does not exist")
    sections = []
    for folder, dirs, _files in os.walk(root):
        dirs[:] = sorted(d for d in dirs if d not in SKIP_DIRS and not d.startswith("."))
        section = _section(Path(folder), root)
        if section:
            sections.append((_order_key(Path(folder), root), section))
    sections = [html_text for _key, html_text in sorted(sections)]
    if not sections:
        raise ConfigError(f"results folder {str(root)!r} holds no figures, tables or findings")
    stamp = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    page = (f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
            f"<title>swarm-assembly: {html.escape(root.name)}</title><style>{STYLE}</style>"
            f"</head><body><h1>swarm-assembly results: {html.escape(root.name)}</h1>"
            f"<p class='note'>built {stamp} from {html.escape(str(root))}</p>"
            + "\n".join(sections) + "</body></html>\n")
    out = root / "report.html"
    tmp = out.with_name(".report.html.tmp")
    tmp.write_text(page, encoding="utf-8")
    os.replace(tmp, out)
    return out
