"""leaderboard/index.html: the leaderboard's table as one static page, sortable by its headers.

Everything is inline (style, script, no network), so the page works opened from disk (file://).
Each cell carries its raw value in data-value; the script sorts the body's rows by it, missing
values (n/a) last in either direction.
"""

from __future__ import annotations

import html
import math
import re

from gcrl_bench.leaderboard import COLUMNS_NOTE, Board, Row, fmt, fmt_estimate, pending_note
from gcrl_bench.scoring import METRICS

LOWER_IS_BETTER = {"Optimality Gap"}

STYLE = """
body { font: 14px/1.45 system-ui, sans-serif; margin: 2em auto; max-width: 110em;
       padding: 0 1em; color: #222; }
table { border-collapse: collapse; margin: 1em 0; }
th, td { border-bottom: 1px solid #ddd; padding: 0.35em 0.6em; text-align: right;
         white-space: nowrap; }
th { background: #f4f4f4; position: sticky; top: 0; }
th button { all: unset; cursor: pointer; font-weight: 600; }
th button:focus-visible { outline: 2px solid #369; }
th[aria-sort="ascending"] button::after { content: " \\25B2"; }
th[aria-sort="descending"] button::after { content: " \\25BC"; }
td.text, th.text { text-align: left; }
tr.empty td { text-align: center; color: #666; font-style: italic; }
.note { color: #444; max-width: 60em; }
.scroll { overflow-x: auto; }
"""

SCRIPT = """
(function () {
  var table = document.getElementById("leaderboard");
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


def _headers(board: Board) -> list[str]:
    cells = [_header("rank", True, "ascending", "ascending"), _header("agent", False, "ascending")]
    cells += [
        _header(m, True, "ascending" if m in LOWER_IS_BETTER else "descending") for m in METRICS
    ]
    cells += [_header("ISB", True, "ascending"), _header("TSB", True, "ascending")]
    cells += [_header(task, True, "descending") for task in board.tasks]
    cells += [_header("authors", False, "ascending"), _header("seeds", True, "descending")]
    return cells


def _cell(value: str, shown: str, text: bool = False, title: str = "") -> str:
    attributes = ' class="text"' if text else ""
    attributes += f' title="{html.escape(title)}"' if title else ""
    return f'<td{attributes} data-value="{html.escape(value)}">{shown}</td>'


def _row(row: Row, tasks: tuple[str, ...]) -> str:
    link = f'<a href="{html.escape(row.link)}">{html.escape(row.name)}</a>'
    about = f"{row.description} (label {row.label}, --agent {row.agent})"
    cells = [_cell(str(row.rank), str(row.rank)), _cell(row.name, link, text=True, title=about)]
    cells += [
        _cell(_raw(row.aggregates[m].value), fmt_estimate(row.aggregates[m])) for m in METRICS
    ]
    cells += [_cell(_raw(row.isb), fmt(row.isb)), _cell(_raw(row.tsb), fmt(row.tsb))]
    cells += [_cell(_raw(row.tasks[t].value), fmt_estimate(row.tasks[t])) for t in tasks]
    authors = ", ".join(row.authors)
    cells += [
        _cell(authors, html.escape(authors), text=True),
        _cell(str(row.seeds), str(row.seeds)),
    ]
    return f'<tr data-name="{html.escape(row.name)}">' + "".join(cells) + "</tr>"


def _body(board: Board, columns: int) -> list[str]:
    if not board.rows:
        return [f'<tr class="empty"><td colspan="{columns}">No submissions yet.</td></tr>']
    return [_row(row, board.tasks) for row in board.rows]


def _code(markdown_text: str) -> str:
    """Escaped text with its `code` spans as <code>."""
    return re.sub(r"`([^`]*)`", r"<code>\1</code>", html.escape(markdown_text))


def page(board: Board) -> str:
    headers = _headers(board)
    note = COLUMNS_NOTE.format(tasks=len(board.tasks), reps=board.reps, seed=board.seed)
    pending = pending_note(board)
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
        f'<p class="note">{html.escape(note)} Click a column header to sort by it; click again to '
        "reverse. Generated by <code>gcrl-bench leaderboard build</code>.</p>",
        '<div class="scroll"><table id="leaderboard">',
        "<thead><tr>" + "".join(headers) + "</tr></thead>",
        "<tbody>",
        *_body(board, len(headers)),
        "</tbody>",
        "</table></div>",
        f'<section id="pending"><h2>Pending</h2><p>{_code(pending)}</p></section>'
        if pending
        else "",
        f"<script>{SCRIPT}</script>",
        "</body>",
        "</html>",
    ]
    return "\n".join(line for line in lines if line) + "\n"
