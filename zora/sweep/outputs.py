"""The sweep's folder: data.csv for Design Explorer, results.csv, and index.html.

``data.csv`` is what Design Explorer loads from a folder served over HTTP (its own-server
mode reads ``<folder>/data.csv``): ``in:<name>`` columns for the inputs, ``out:<name>
[unit]`` columns for the metrics (counts without a unit, integers as integers, floats to
ten significant digits), ``img`` (the preview PNG) and ``threeD`` (a three.js JSON scene),
both paths relative to the folder. ``results.csv`` is the same table under the name
earlier versions wrote. One row per variant in variant order, and nothing that depends
on timing, so the same sweep gives the same file whichever executor ran it.
``status.csv`` beside it holds status, error and wall time.
``index.html`` is one self-contained page (no network): thumbnails, a sortable table and a
scatter plot of any two columns.
"""

from __future__ import annotations

import csv
import html
import io
import json
from pathlib import Path
from typing import Any

from zora.io.atomic import write_text_atomic

_UNITS = (("_m2", "m^2"), ("_m", "m"), ("_deg", "deg"), ("_s", "s"), ("_J", "J"),
          ("_N", "N"))


def metric_header(name: str) -> str:
    """``edge_length_mean_m`` -> ``out:edge_length_mean [m]``."""
    for suffix, unit in _UNITS:
        if name.endswith(suffix):
            return f"out:{name[: -len(suffix)]} [{unit}]"
    return f"out:{name}"


def _cell(value: Any) -> str:
    if isinstance(value, bool):
        return str(int(value))
    if isinstance(value, float):
        return f"{value:.10g}"
    return "" if value is None else str(value)


def _counts(records: dict[str, dict], metrics: list[str]) -> set[str]:
    """The metrics that are whole numbers in every record (counts: no unit)."""
    out = set()
    for m in metrics:
        values = [r["metrics"][m] for r in records.values() if m in r.get("metrics", {})]
        if values and all(isinstance(v, int) for v in values):
            out.add(m)
    return out


def write_results(out: Path, variants: list[Any], records: dict[str, dict]) -> None:
    """Write results.csv and status.csv for every variant that has a record."""
    inputs = list(variants[0].params) if variants else []
    metrics: list[str] = []
    for rec in records.values():
        for key in rec.get("metrics", {}):
            if key not in metrics:
                metrics.append(key)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    counts = _counts(records, metrics)
    w.writerow([f"in:{n}" for n in inputs] +
               [f"out:{m}" if m in counts else metric_header(m) for m in metrics] +
               ["img", "threeD"])
    status = io.StringIO()
    s = csv.writer(status, lineterminator="\n")
    s.writerow(["id", "status", "error", "wall_s"])
    for v in variants:
        rec = records.get(v.id)
        if rec is None:
            continue
        ok = rec["status"] == "done"
        row = [_cell(v.params[n]) for n in inputs]
        row += [_cell(rec["metrics"].get(m)) if ok else "" for m in metrics]
        row += [f"runs/{v.id}/preview.png" if ok else "", f"runs/{v.id}/model.json" if ok else ""]
        w.writerow(row)
        s.writerow([v.id, rec["status"], rec.get("error", ""), f"{rec.get('wall_s', 0):.2f}"])
    write_text_atomic(out / "data.csv", buf.getvalue())
    write_text_atomic(out / "results.csv", buf.getvalue())
    write_text_atomic(out / "status.csv", status.getvalue())


_PAGE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>ZORA sweep: {title}</title>
<style>
body {{ font: 14px system-ui, sans-serif; margin: 1.5em; color: #222; }}
table {{ border-collapse: collapse; }} th, td {{ border-bottom: 1px solid #ddd; padding: 3px 6px;
text-align: right; }} th {{ cursor: pointer; background: #f4f4f4; position: sticky; top: 0; }}
td img {{ height: 60px; }} .failed td {{ color: #a00; }} #plot {{ border: 1px solid #ccc; }}
.dot {{ fill: #369; opacity: .8; }} .dot.hidden {{ opacity: .1; }}
</style></head><body>
<h1>ZORA sweep: {title}</h1>
<p>{summary}</p>
<div><label>x <select id="x"></select></label> <label>y <select id="y"></select></label>
<label>show where <select id="f"></select> &ge; <input id="fmin" size="8"> and &le;
<input id="fmax" size="8"></label></div>
<svg id="plot" width="640" height="360"></svg>
<table id="t"><thead></thead><tbody></tbody></table>
<script>
const rows = {rows};
const cols = {cols};
const num = c => rows.some(r => typeof r[c] === "number");
const numeric = cols.filter(num);
for (const id of ["x", "y", "f"]) {{
  const s = document.getElementById(id);
  for (const c of numeric) s.add(new Option(c, c));
}}
document.getElementById("y").selectedIndex = Math.min(1, numeric.length - 1);
function visible(r) {{
  const f = document.getElementById("f").value;
  const lo = parseFloat(document.getElementById("fmin").value);
  const hi = parseFloat(document.getElementById("fmax").value);
  const v = r[f];
  return !(typeof v === "number" && ((!isNaN(lo) && v < lo) || (!isNaN(hi) && v > hi)));
}}
function plot() {{
  const svg = document.getElementById("plot"), x = document.getElementById("x").value,
        y = document.getElementById("y").value, W = 640, H = 360, P = 40;
  const ok = rows.filter(r => typeof r[x] === "number" && typeof r[y] === "number");
  const ext = c => [Math.min(...ok.map(r => r[c])), Math.max(...ok.map(r => r[c]))];
  const [x0, x1] = ext(x), [y0, y1] = ext(y);
  const sx = v => P + (W - 2 * P) * (x1 > x0 ? (v - x0) / (x1 - x0) : .5);
  const sy = v => H - P - (H - 2 * P) * (y1 > y0 ? (v - y0) / (y1 - y0) : .5);
  let s = `<text x="${{W / 2}}" y="${{H - 8}}" text-anchor="middle">${{x}}</text>` +
          `<text x="12" y="${{H / 2}}" transform="rotate(-90 12 ${{H / 2}})" ` +
          `text-anchor="middle">${{y}}</text>`;
  for (const r of ok) s += `<circle class="dot ${{visible(r) ? "" : "hidden"}}" r="5" ` +
      `cx="${{sx(r[x])}}" cy="${{sy(r[y])}}"><title>${{r.id}}</title></circle>`;
  svg.innerHTML = s;
}}
let order = {{col: "id", dir: 1}};
function table() {{
  const t = document.getElementById("t");
  t.tHead.innerHTML = "<tr><th>preview</th>" + ["id", "status", ...cols].map(
      c => `<th data-c="${{c}}">${{c}}</th>`).join("") + "</tr>";
  const sorted = rows.filter(visible).sort((a, b) => (a[order.col] > b[order.col] ? 1 :
      a[order.col] < b[order.col] ? -1 : 0) * order.dir);
  t.tBodies[0].innerHTML = sorted.map(r => `<tr class="${{r.status}}"><td>` +
      (r.img ? `<a href="${{r.img}}"><img src="${{r.img}}" alt="${{r.id}}"></a>` : "") +
      "</td>" + ["id", "status", ...cols].map(c => `<td>${{typeof r[c] === "number" ?
      +r[c].toPrecision(4) : (r[c] ?? "")}}</td>`).join("") + "</tr>").join("");
  for (const th of t.tHead.querySelectorAll("th[data-c]")) th.onclick = () => {{
    order = {{col: th.dataset.c, dir: order.col === th.dataset.c ? -order.dir : 1}}; table();
  }};
}}
for (const id of ["x", "y", "f", "fmin", "fmax"])
  document.getElementById(id).oninput = () => {{ plot(); table(); }};
plot(); table();
</script></body></html>
"""


def write_gallery(out: Path, title: str, variants: list[Any], records: dict[str, dict]) -> None:
    """Write index.html: every variant that has a record, with its preview and metrics."""
    cols: list[str] = list(variants[0].params) if variants else []
    for rec in records.values():
        for key in rec.get("metrics", {}):
            if key not in cols:
                cols.append(key)
    rows = []
    for v in variants:
        rec = records.get(v.id)
        if rec is None:
            continue
        row: dict[str, Any] = {"id": v.id, "status": rec["status"], **v.params}
        if rec["status"] == "done":
            row.update(rec["metrics"])
            row["img"] = f"runs/{v.id}/preview.png"
        else:
            row["error"] = rec.get("error", "")
        rows.append(row)
    done = sum(r["status"] == "done" for r in rows)
    summary = f"{len(variants)} variants: {done} done, {len(rows) - done} failed, " \
              f"{len(variants) - len(rows)} not run"
    page = _PAGE.format(title=html.escape(title), summary=html.escape(summary),
                        rows=json.dumps(rows).replace("</", "<\\/"),
                        cols=json.dumps(cols))
    write_text_atomic(out / "index.html", page)
