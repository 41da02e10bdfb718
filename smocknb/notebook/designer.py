"""PatternDesigner: draw a unit smocking pattern on a square or triangular grid by clicking points, and see
live its Tangram, its closing (η slider) and the well-constrained verdict of Remark B.1 with the reason when
it fails."""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any

import ipywidgets as W

from ..errors import SmockError
from ..pattern import FinitePattern, UnitPattern, builtin_names, load_pattern

PALETTE = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#e377c2", "#7f7f7f",
           "#bcbd22"]


class PatternDesigner:
    """Click grid points to build stitching lines (a click on a point of the current line removes it; a
    click on another line's point selects that line). ``widget`` shows it; the parts are attributes so
    that scripts and tests can drive it."""

    def __init__(self, pattern: str | UnitPattern | None = None, grid: tuple[int, int] = (4, 2)) -> None:
        self.lines: list[list[tuple[int, int]]] = []
        self.current = -1
        self.result: Any = None
        self.name = W.Text(value="my_pattern", description="name", layout=W.Layout(width="260px"))
        self.gx = W.BoundedIntText(value=grid[0], min=1, max=24, description="cells x", layout=W.Layout(width="160px"))
        self.gy = W.BoundedIntText(value=grid[1], min=1, max=24, description="cells y", layout=W.Layout(width="160px"))
        self.periodic = W.Checkbox(value=True, description="periodic (unit pattern)", indent=False)
        self.lattice = W.Dropdown(options=["square", "triangular"], value="square", description="grid",
                                  layout=W.Layout(width="200px"))
        self._positions: Any = None  # moved grid points of a loaded pattern, kept while its grid is kept
        self.new_line = W.Button(description="new line", icon="plus")
        self.delete_line = W.Button(description="delete line", icon="trash")
        self.clear = W.Button(description="clear", icon="eraser")
        self.verdict = W.HTML()
        self.tangram_view = W.HTML()
        self.eta = W.FloatSlider(value=0.0, min=0.0, max=1.0, step=0.05, description="η", continuous_update=False)
        self.grid_box = W.GridBox()
        self.path = W.Text(value="my_pattern.json", description="file", layout=W.Layout(width="300px"))
        self.save_button = W.Button(description="save (.json / .usp)", icon="save")
        self.load_choice = W.Dropdown(options=["(file above)", *builtin_names()], description="load")
        self.load_button = W.Button(description="load", icon="folder-open")
        self.message = W.HTML()
        self.new_line.on_click(lambda _b: self._new_line())
        self.delete_line.on_click(lambda _b: self._delete_line())
        self.clear.on_click(lambda _b: self._clear())
        self.save_button.on_click(lambda _b: self.save(self.path.value))
        self.load_button.on_click(lambda _b: self._load_clicked())
        for w in (self.gx, self.gy, self.periodic, self.lattice):
            w.observe(lambda _c: self._rebuild_grid(), names="value")
        self.eta.observe(lambda _c: self._draw(), names="value")
        self.widget = W.VBox([
            W.HBox([self.name, self.gx, self.gy, self.lattice, self.periodic]),
            W.HBox([self.new_line, self.delete_line, self.clear]),
            W.HBox([self.grid_box, W.VBox([self.verdict, self.eta, self.tangram_view])]),
            W.HBox([self.path, self.save_button, self.load_choice, self.load_button]), self.message,
        ])
        self.widget.add_class("smocknb-designer")
        self.verdict.add_class("smocknb-designer-verdict")
        if pattern is not None:
            self.load(pattern)
        else:
            self._rebuild_grid()

    def _ipython_display_(self) -> None:  # pragma: no cover - display hook
        from IPython.display import display

        display(self.widget)

    # ------------------------------------------------------------------ editing
    def button(self, x: int, y: int) -> W.Button:
        """The grid button of point (x, y)."""
        return self._buttons[(x, y)]

    def click(self, x: int, y: int) -> None:
        """What a click on grid point (x, y) does."""
        p = (x, y)
        for k, line in enumerate(self.lines):
            if p in line:
                if k == self.current:
                    line.remove(p)
                else:
                    self.current = k
                self._changed()
                return
        if self.current < 0:
            self._new_line(update=False)
        self.lines[self.current].append(p)
        self._changed()

    def _new_line(self, update: bool = True) -> None:
        if self.current >= 0 and not self.lines[self.current]:
            return
        self.lines.append([])
        self.current = len(self.lines) - 1
        if update:
            self._changed()

    def _delete_line(self) -> None:
        if 0 <= self.current < len(self.lines):
            del self.lines[self.current]
            self.current = len(self.lines) - 1
        self._changed()

    def _clear(self) -> None:
        self.lines, self.current = [], -1
        self._changed()

    def _rebuild_grid(self) -> None:
        X, Y = int(self.gx.value), int(self.gy.value)
        if self._positions is not None and self._positions[0] != (X, Y, self.lattice.value):
            self._positions = None
        self.lines = [[p for p in line if p[0] <= X and p[1] <= Y] for line in self.lines]
        self._buttons: dict[tuple[int, int], W.Button] = {}
        tri = self.lattice.value == "triangular"
        cells = []
        for y in range(Y, -1, -1):
            for x in range(X + 1):
                lay = W.Layout(width="28px", height="28px")
                if tri:  # row y is shifted by y half cells: point (x, y) sits at x + y/2
                    lay = W.Layout(width="28px", height="28px", grid_row=str(Y - y + 1),
                                   grid_column=f"{2 * x + y + 1} / span 2")
                b = W.Button(description="", tooltip=f"({x}, {y})", layout=lay)
                b.on_click(lambda _b, x=x, y=y: self.click(x, y))
                self._buttons[(x, y)] = b
                cells.append(b)
        self.grid_box.children = cells
        if tri:
            cols = 2 * (X + 1) + Y
            self.grid_box.layout = W.Layout(grid_template_columns=f"repeat({cols}, 15px)", grid_gap="2px 0px",
                                            width=f"{15 * cols + 8}px", flex="0 0 auto")
        else:
            self.grid_box.layout = W.Layout(grid_template_columns=f"repeat({X + 1}, 30px)", grid_gap="2px",
                                            width=f"{32 * (X + 1) + 8}px", flex="0 0 auto")
        self._changed()

    # ------------------------------------------------------------------ pattern and closing
    def pattern(self) -> UnitPattern | FinitePattern:
        """The pattern drawn so far (raises PatternError with the reason when it is not valid)."""
        lines = tuple(tuple(line) for line in self.lines if line)
        pos = self._positions[1] if self._positions is not None else None
        unit = UnitPattern(name=self.name.value or "pattern", grid=(int(self.gx.value), int(self.gy.value)),
                           lines=lines, provenance="drawn in smocknb's PatternDesigner", lattice=self.lattice.value,
                           positions=pos)
        if self.periodic.value:
            return unit
        X = unit.X
        fp = unit.tile(1, 1)
        return FinitePattern(name=unit.name, vertices=fp.vertices, faces=fp.faces,
                             lines=tuple(fp.lines), grid_shape=(X + 1, unit.Y + 1))

    def _changed(self) -> None:
        for b in self._buttons.values():
            b.style.button_color = None
            b.description = ""
        for k, line in enumerate(self.lines):
            for m, p in enumerate(line):
                if p in self._buttons:
                    b = self._buttons[p]
                    b.style.button_color = PALETTE[k % len(PALETTE)]
                    b.description = str(m + 1) if k == self.current else ""
        from ..stages.closing import close_tangram

        self.result = None
        try:
            pat = self.pattern()
            self.result = close_tangram(pat, {"steps": 5})
        except SmockError as exc:
            self.verdict.value = f"<span style='color:#a66'>not a pattern yet: {html.escape(str(exc))}</span>"
            self.tangram_view.value = ""
            return
        r = self.result
        color = "#2e8b57" if r.well_constrained else "#b00020"
        word = "well-constrained" if r.well_constrained else "ill-constrained"
        self.verdict.value = (f"<b style='color:{color}'>{word}</b> — {html.escape(r.reason)}; "
                              f"{r.tangram.summary()['underlay_faces']} underlay faces, "
                              f"{r.tangram.summary()['pleat_faces']} pleat faces, flexes {r.flexes}")
        self._draw()

    def _draw(self) -> None:
        if self.result is None:
            return
        from ..svg import configuration_svg

        r = self.result
        self.tangram_view.value = configuration_svg(r, r.configuration(float(self.eta.value)), width=380)

    # ------------------------------------------------------------------ files
    def save(self, path: str | Path) -> Path:
        """Save the drawn unit pattern as our JSON or as .usp (by the file's suffix)."""
        try:
            pat = self.pattern()
            if not isinstance(pat, UnitPattern):
                raise SmockError("only periodic unit patterns are saved as .json or .usp; tick 'periodic'.")
            out = pat.save(path)
        except SmockError as exc:
            self.message.value = f"<span style='color:#b00020'>error: {html.escape(str(exc))}</span>"
            raise
        self.message.value = f"saved {html.escape(str(out))}"
        return out

    def _load_clicked(self) -> None:
        spec = self.path.value if self.load_choice.value == "(file above)" else self.load_choice.value
        try:
            self.load(spec)
        except SmockError as exc:
            self.message.value = f"<span style='color:#b00020'>error: {html.escape(str(exc))}</span>"

    def load(self, spec: str | UnitPattern) -> None:
        """Load a built-in name, a .json / .usp file, or a UnitPattern into the designer."""
        pat = load_pattern(spec)
        if not isinstance(pat, UnitPattern):
            raise SmockError("the designer edits unit patterns; a full-pattern .obj cannot be loaded here.")
        self.lines = [list(line) for line in pat.lines]
        self.current = len(self.lines) - 1
        self.name.value = pat.name
        self._positions = (pat.grid + (pat.lattice,), pat.positions) if pat.positions else None
        with self.gx.hold_trait_notifications(), self.gy.hold_trait_notifications(), \
                self.lattice.hold_trait_notifications():
            self.gx.value, self.gy.value = pat.grid
            self.lattice.value = pat.lattice
        self.periodic.value = True
        self._rebuild_grid()
        self.message.value = f"loaded {html.escape(pat.name)}"
