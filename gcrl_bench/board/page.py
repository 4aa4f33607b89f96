"""leaderboard/index.html: the leaderboard's tables, one per track, as one static page, sortable
by their headers.

Everything is inline (style, script, no network) but the plots beside it, so the page works opened
from disk (file://). Each cell carries its raw value in data-value (the bias columns their
distance from 0, so that sorting puts the smallest bias first); the script sorts a table's rows by
it, missing values (n/a) last in either direction. Rank and agent stay in view while the task
columns scroll.
"""

from __future__ import annotations

import html
import math
import re

from gcrl_bench.board.standings import (
    Board,
    Estimate,
    Row,
    TrackBoard,
    pending_note,
    shared_note,
    track_note,
)
from gcrl_bench.report.scoring import METRICS
from gcrl_bench.report.tables import TIE_DECIMALS, fmt, fmt_interval

LOWER_IS_BETTER = {"Optimality Gap"}

STYLE = """
body { font: 14px/1.45 system-ui, sans-serif; margin: 1.5em auto; max-width: 96em;
       padding: 0 1em; color: #222; }
h2 { margin: 1.2em 0 0.2em; }
table { border-collapse: separate; border-spacing: 0; margin: 1em 0; }
th, td { border-bottom: 1px solid #ddd; padding: 0.35em 0.6em; text-align: right;
         white-space: nowrap; background: #fff; }
th { background: #f4f4f4; position: sticky; top: 0; z-index: 1; }
th:nth-child(-n+2), td:nth-child(-n+2) { position: sticky; z-index: 2; }
th:nth-child(1), td:nth-child(1) { left: 0; min-width: 3em; }
th:nth-child(2), td:nth-child(2) { left: 4.2em; border-right: 1px solid #ccc; }
th:nth-child(-n+2) { z-index: 3; }
th button { all: unset; cursor: pointer; font-weight: 600; }
th button:focus-visible { outline: 2px solid #369; }
th[aria-sort="ascending"] button::after { content: " \\25B2"; }
th[aria-sort="descending"] button::after { content: " \\25BC"; }
td.text, th.text { text-align: left; }
td.wrap { white-space: normal; max-width: 15em; }
.ci { display: block; font-size: 85%; color: #666; }
tr.empty td { text-align: center; color: #666; font-style: italic; }
.note { color: #444; max-width: 70em; margin: 0.3em 0; }
.scroll { overflow-x: auto; max-width: 100%; }
figure { display: inline-block; margin: 0 1em 1em 0; }
figure img { max-width: 40em; width: 100%; }
"""

SCRIPT = """
(function () {
  function sortable(table) {
    var headers = Array.prototype.slice.call(table.tHead.rows[0].cells);
    function value(row, column, numeric) {
      var raw = row.cells[column].getAttribute("data-value");
      if (!numeric) return raw;
      var number = parseFloat(raw);
      return isNaN(number) ? null : number;
    }
    function sortBy(column) {
      var header = headers[column];
      var numeric = header.getAttribute("data-type") === "num";
      var current = header.getAttribute("aria-sort");
      var first = header.getAttribute("data-first");
      var direction = current === "ascending" ? "descending"
        : current === "descending" ? "ascending" : first;
      var sign = direction === "ascending" ? 1 : -1;
      var body = table.tBodies[0];
      var rows = Array.prototype.slice.call(body.querySelectorAll("tr[data-name]"));
      rows.sort(function (a, b) {
        var x = value(a, column, numeric), y = value(b, column, numeric);
        if (x === null || y === null) return (x === null) - (y === null);  // n/a last
        if (x < y) return -sign;
        if (x > y) return sign;
        return value(a, 0, true) - value(b, 0, true);  // ties: by rank
      });
      rows.forEach(function (row) { body.appendChild(row); });
      headers.forEach(function (h) { h.removeAttribute("aria-sort"); });
      header.setAttribute("aria-sort", direction);
    }
    headers.forEach(function (header, column) {
      header.querySelector("button").addEventListener("click", function () { sortBy(column); });
    });
  }
  Array.prototype.forEach.call(document.querySelectorAll("table.board"), sortable);
})();
"""


def _raw(x: float) -> str:
    return "" if math.isnan(x) else repr(float(x))


def _header(title: str, numeric: bool, first: str, sorted_as: str | None = None) -> str:
    kind = "num" if numeric else "text"
    aria = f' aria-sort="{sorted_as}"' if sorted_as else ""
    return (
        f'<th class="{kind}" data-type="{kind}" data-first="{first}"{aria}>'
        f'<button type="button">{html.escape(title)}</button></th>'
    )


def _headers(tasks: tuple[str, ...]) -> list[str]:
    cells = [_header("rank", True, "ascending", "ascending"), _header("agent", False, "ascending")]
    cells += [
        _header(m, True, "ascending" if m in LOWER_IS_BETTER else "descending") for m in METRICS
    ]
    cells += [_header("ISB", True, "ascending"), _header("TSB", True, "ascending")]
    cells += [_header(task, True, "descending") for task in tasks]
    cells += [_header("seeds", True, "descending"), _header("verified", True, "descending")]
    cells += [_header("authors", False, "ascending")]
    return cells


def _cell(value: str, shown: str, text: bool = False, title: str = "") -> str:
    attributes = ' class="text"' if text else ""
    attributes += f' title="{html.escape(title)}"' if title else ""
    return f'<td{attributes} data-value="{html.escape(value)}">{shown}</td>'


def _estimate_cell(x: Estimate, raw: float) -> str:
    """The value, its interval under it in small print (the column stays narrow)."""
    shown = html.escape(fmt(x.value))
    if x.low == x.low:  # not nan
        shown += f' <span class="ci">{html.escape(fmt_interval(x.low, x.high))}</span>'
    return _cell(_raw(raw), shown)


def _bias_cell(x: float) -> str:
    return _cell(_raw(abs(x)), html.escape(fmt(x)), title="sorted by distance from 0")


def _row(row: Row, tasks: tuple[str, ...]) -> str:
    link = f'<a href="{html.escape(row.link)}">{html.escape(row.name)}</a>'
    about = f"{row.description} (label {row.label}, --agent {row.agent})"
    cells = [_cell(str(row.rank), str(row.rank)), _cell(row.name, link, text=True, title=about)]
    cells += [  # equal to TIE_DECIMALS, the page's sort leaves a tie in rank order
        _estimate_cell(row.aggregates[m], round(row.aggregates[m].value, TIE_DECIMALS))
        for m in METRICS
    ]
    cells += [_bias_cell(row.isb), _bias_cell(row.tsb)]
    cells += [_estimate_cell(row.tasks[t], row.tasks[t].value) for t in tasks]
    verified = row.verified_cell
    replayed = row.verified.share if row.verified else 0.0  # sorted by the share made again
    authors = ", ".join(row.authors)
    cells += [
        _cell(str(row.seeds), str(row.seeds)),
        _cell(_raw(replayed), html.escape(verified), title=str(row.verified or "")),
        _cell(authors, html.escape(authors), text=True).replace(
            'class="text"', 'class="text wrap"'
        ),
    ]
    return f'<tr data-name="{html.escape(row.name)}">' + "".join(cells) + "</tr>"


def _body(tb: TrackBoard, columns: int) -> list[str]:
    if not tb.rows:
        return [f'<tr class="empty"><td colspan="{columns}">No submissions yet.</td></tr>']
    return [_row(row, tb.track.tasks) for row in tb.rows]


def _code(markdown_text: str) -> str:
    """Escaped text with its `code` spans as <code> and **bold** as <strong>."""
    text = re.sub(r"`([^`]*)`", r"<code>\1</code>", html.escape(markdown_text))
    return re.sub(r"\*\*([^*]*)\*\*", r"<strong>\1</strong>", text)


def _section(tb: TrackBoard, board: Board) -> list[str]:
    name = tb.track.name
    headers = _headers(tb.track.tasks)
    pending = pending_note(tb)
    plots = [
        f'<figure><img src="{html.escape(tb.plot(kind))}" alt="{html.escape(name)} {kind}">'
        f"<figcaption>{kind}</figcaption></figure>"
        for kind in ("aggregates", "profiles")
    ]
    return [
        f'<section id="track-{html.escape(name)}">',
        f"<h2>Track: {html.escape(name)}</h2>",
        f'<p class="note">{_code(track_note(tb))} <a href="#how-to-read">How to read the '
        "table</a>.</p>",
        f'<div class="scroll"><table class="board" id="board-{html.escape(name)}">',
        "<thead><tr>" + "".join(headers) + "</tr></thead>",
        "<tbody>",
        *_body(tb, len(headers)),
        "</tbody>",
        "</table></div>",
        *(plots if tb.rows else []),
        f'<p class="pending">{_code(pending)}</p>' if pending else "",
        "</section>",
    ]


def page(board: Board) -> str:
    lines = [
        "<!doctype html>",
        '<html lang="en">',
        "<head>",
        '<meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        "<title>gcrl-bench leaderboard</title>",
        f"<style>{STYLE}</style>",
        "</head>",
        "<body>",
        "<h1>gcrl-bench leaderboard</h1>",
        '<p class="note">One table per track. Click a column header to sort by it; click again '
        "to reverse. Generated by <code>gcrl-bench leaderboard build</code>.</p>",
    ]
    for tb in board.tracks:
        lines += _section(tb, board)
    lines += [
        '<section id="how-to-read">',
        "<h2>How to read the tables</h2>",
        f'<p class="note">{_code(shared_note(board.reps, board.seed))}</p>',
        "</section>",
    ]
    lines += [f"<script>{SCRIPT}</script>", "</body>", "</html>"]
    return "\n".join(line for line in lines if line) + "\n"
