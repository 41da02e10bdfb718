"""PipelinePanel: one section per stage with its controls and a Run button, a status strip, progress for
the long stages, a Stop button for optimize, the views bound to the results and a save control."""

from __future__ import annotations

import asyncio
import html
from typing import Any

import ipywidgets as W

from ..errors import SmockError
from ..mesh import BUILTINS
from ..pattern import builtin_names
from .controls import stage_controls
from .views2d import svg_view

COLORS = {"ready": "#2e8b57", "stale": "#d08c00", "missing": "#999999", "running": "#1f6fb5", "stopped": "#b03a2e"}


class PipelinePanel:
    """Widgets around a :class:`smocknb.Pipeline`: change a control and the stages downstream turn stale;
    nothing recomputes until you press Run (the closing η slider updates its drawing live).

    ``panel.widget`` is the whole panel; ``panel.run_buttons[stage]``, ``panel.controls[stage][name]`` and
    ``panel.stop_button`` are there for scripts and tests.
    """

    def __init__(self, pipe: Any) -> None:
        self.pipe = pipe
        self.running: str | None = None
        self._stop = False
        self._task: asyncio.Task | None = None
        self.status = W.HTML()
        self.message = W.HTML()
        self.pattern = W.Dropdown(options=builtin_names(), value=pipe.pattern.name if pipe.pattern.name in
                                  builtin_names() else None, description="pattern")
        mesh_opts = [f"builtin:{n}" for n in BUILTINS]
        mesh_now = pipe.mesh if isinstance(pipe.mesh, str) else None
        self.mesh = W.Combobox(options=mesh_opts, value=mesh_now or "", placeholder="builtin:saddle or a path",
                               description="surface", ensure_option=False)
        self.pattern.observe(self._on_pattern, names="value")
        self.mesh.observe(self._on_mesh, names="value")
        self.controls: dict[str, dict[str, W.Widget]] = {}
        self.run_buttons: dict[str, W.Button] = {}
        self.progress = W.IntProgress(value=0, min=0, max=100, description="", layout=W.Layout(width="360px"))
        self.progress_label = W.Label()
        self.stop_button = W.Button(description="Stop", icon="stop", button_style="danger", disabled=True)
        self.stop_button.on_click(self._on_stop)
        self.run_all_button = W.Button(description="Run all", icon="forward", button_style="success")
        self.run_all_button.on_click(self._on_run_all_click)
        sections = []
        for spec in pipe.stages:
            ctl = stage_controls(pipe, spec.name)
            for w in ctl.values():
                w.observe(lambda _ch: self.refresh(), names="value")
            self.controls[spec.name] = ctl
            b = W.Button(description=f"Run {spec.name}", icon="play", button_style="primary")
            b.on_click(lambda _b, s=spec.name: self.run(s))
            self.run_buttons[spec.name] = b
            head = W.HTML(f"<b>{html.escape(spec.title)}</b> "
                          f"<span style='color:#777'>({html.escape(spec.paper)})</span>")
            sections.append(W.VBox([head, *ctl.values(), b]))
        self.accordion = W.Accordion(children=sections, titles=tuple(s.name for s in pipe.stages))
        self.views = W.Tab()
        self.save_dir = W.Text(value="smocknb-out", description="folder")
        self.save_size = W.BoundedFloatText(value=200.0, min=1.0, max=1e5, description="size (mm)")
        self.save_button = W.Button(description="Save files", icon="save")
        self.save_button.on_click(self._on_save)
        self.eta = W.FloatSlider(value=0.0, min=0.0, max=1.0, step=0.05, description="η (live)",
                                 continuous_update=False)
        self.eta.observe(self._on_eta, names="value")
        self.closing_view = W.HTML()
        self.widget = W.VBox([
            W.HBox([self.pattern, self.mesh, self.run_all_button]), self.status,
            W.HBox([self.accordion, W.VBox([self.views], layout=W.Layout(width="680px"))]),
            W.HBox([self.progress, self.stop_button, self.progress_label]), self.message,
            W.HBox([self.save_dir, self.save_size, self.save_button]),
        ])
        self.widget.add_class("smocknb-panel")
        self.eta.add_class("smocknb-eta")
        self.closing_view.add_class("smocknb-closing-view")
        self.run_all_button.add_class("smocknb-run-all")
        self.stop_button.add_class("smocknb-stop")
        self.progress_label.add_class("smocknb-progress-label")
        self.status.add_class("smocknb-status-strip")
        self.refresh()
        if any(v == "ready" for v in pipe.status().values()):
            self.show()

    def _ipython_display_(self) -> None:  # pragma: no cover - display hook
        from IPython.display import display

        display(self.widget)

    # ------------------------------------------------------------------ state
    def refresh(self) -> None:
        st = self.pipe.status()
        if self.running:
            st[self.running] = "running"
        chips = "".join(f"<span style='background:{COLORS[v]};color:white;border-radius:4px;padding:2px 8px;"
                        f"margin-right:4px'>{k}: {v}</span>" for k, v in st.items())
        self.status.value = f"<div class='smocknb-status'>{chips}</div>"
        for spec in self.pipe.stages:
            ready = all(st.get(n) == "ready" for n in spec.needs) and not self.running
            self.run_buttons[spec.name].disabled = (not ready and spec.needs != ()) or bool(self.running)
        self.stop_button.disabled = self.running != "optimize"
        self.run_all_button.disabled = bool(self.running)

    def _error(self, exc: Exception) -> None:
        self.message.value = (f"<div class='smocknb-error' style='color:#b00020'><b>error:</b> "
                              f"{html.escape(str(exc))}</div>")

    def _on_pattern(self, change: dict) -> None:
        if change["new"]:
            self._guard(lambda: self.pipe.set_params(pattern=change["new"]))
        self.refresh()

    def _on_mesh(self, change: dict) -> None:
        if change["new"]:
            self.pipe.set_params(mesh=change["new"])
        self.refresh()

    def _guard(self, fn: Any) -> bool:
        try:
            fn()
        except SmockError as exc:
            self._error(exc)
            return False
        self.message.value = ""
        return True

    # ------------------------------------------------------------------ running
    def run(self, stage: str) -> None:
        """Run a stage (upstream stages must be ready). optimize runs asynchronously in a kernel, so that
        Stop is honoured; elsewhere (scripts, tests) it blocks."""
        if stage == "optimize":
            try:
                loop = asyncio.get_running_loop()
            except RuntimeError:
                loop = None
            if loop is not None:
                self._task = loop.create_task(self._run_optimize_async())
                return
            self._run_optimize_blocking()
            return
        self.running = stage
        self.refresh()

        def progress(name: str, step: int, value: float) -> None:
            self.progress.max = self.pipe.params(name)["iterations"] if name == "preview" else 100
            self.progress.value = min(step, self.progress.max)
            self.progress_label.value = f"{name}: iteration {step}, energy {value:.3g}"

        ok = self._guard(lambda: self.pipe.run(until=stage, progress=progress))
        self.running = None
        self.refresh()
        if ok:
            self.show()

    def _on_run_all_click(self, _b: Any) -> None:
        try:
            loop = asyncio.get_running_loop()
        except RuntimeError:
            self.run_all()
            return
        self._task = loop.create_task(self._run_all_async())

    async def _run_all_async(self) -> None:
        """Run all from the button in a kernel: optimize yields to the event loop, so Stop works."""
        for spec in self.pipe.stages:
            if self.pipe.status()[spec.name] == "ready":
                continue
            if spec.name == "optimize":
                await self._run_optimize_async()
                if self.pipe.optimize is not None and self.pipe.optimize.stopped:
                    return
            else:
                self.run(spec.name)
                await asyncio.sleep(0)
            if self.pipe.status()[spec.name] != "ready":
                return

    def run_all(self) -> None:
        """Run every stage that is not ready, in order (blocking; the Run all button runs it as a task)."""
        for spec in self.pipe.stages:
            if self.pipe.status()[spec.name] != "ready":
                if spec.name == "optimize":
                    self._run_optimize_blocking()
                else:
                    self.run(spec.name)
                if self.pipe.status()[spec.name] != "ready":
                    return

    def _optimize_steps(self):
        self._stop = False
        self.running = "optimize"
        self.refresh()
        decay_max = self.pipe.params("optimize")
        from ..stages.optimize import schedule_of

        self.progress.max = schedule_of(decay_max)[1]
        gen = self.pipe.iterate_optimize()
        try:
            for snap in gen:
                self.progress.value = snap.iteration + 1
                self.progress_label.value = f"optimize: iteration {snap.iteration}, E_shape {snap.E_shape:.3g}"
                yield snap
                if self._stop:
                    break
        finally:
            gen.close()
            self.running = None
            self.refresh()

    def _run_optimize_blocking(self) -> None:
        try:
            for _ in self._optimize_steps():
                pass
        except SmockError as exc:
            self._error(exc)
            return
        self.show()

    async def _run_optimize_async(self) -> None:
        try:
            for _ in self._optimize_steps():
                await asyncio.sleep(0.01)  # let the kernel handle widget messages (the Stop button)
        except SmockError as exc:
            self._error(exc)
            return
        self.show()

    def _on_stop(self, _b: Any) -> None:
        self._stop = True

    # ------------------------------------------------------------------ views
    def _on_eta(self, change: dict) -> None:
        res = self.pipe.closing
        if res is not None:
            from ..svg import configuration_svg

            self.closing_view.value = configuration_svg(res, res.configuration(float(change["new"])), width=520)

    def show(self) -> None:
        """Rebuild the views from the current results."""
        from .views2d import energy_figure
        from .views3d import pipeline_scene

        tabs, titles = [], []
        st = self.pipe.status()
        if st["closing"] == "ready":
            self._on_eta({"new": self.eta.value})
            tabs.append(W.VBox([self.eta, self.closing_view]))
            titles.append("closing")
        if st["field"] == "ready":
            self.scene = pipeline_scene(self.pipe)
            tabs.append(self.scene.widget)
            titles.append("3D")
        if st["cut"] == "ready" and getattr(self.pipe.cut, "seamless", False):
            from .seamless_views import seamless_fabric_svg

            tabs.append(svg_view(seamless_fabric_svg(self.pipe)))  # pieces and both sides of every seam
            titles.append("fabric pieces")
        if st["optimize"] == "ready":
            from ..export import pattern_dict, pattern_svg

            data = pattern_dict(self.pipe, 1.0)
            tabs.append(svg_view(pattern_svg(data, f"{self.pipe.pattern.name} (units of the mesh)")))
            titles.append("pattern")
            out = W.Output()
            with out:
                import matplotlib.pyplot as plt
                from IPython.display import display

                fig = energy_figure(self.pipe.optimize)
                display(fig)
                plt.close(fig)
            tabs.append(out)
            titles.append("energy")
        self.views.children = tabs
        self.views.titles = tuple(titles)

    def _on_save(self, _b: Any) -> None:
        from ..export import write_design

        if self.pipe.status()["optimize"] != "ready":
            self._error(SmockError("run optimize before saving the pattern"))
            return
        if self._guard(lambda: write_design(self.pipe, self.save_dir.value, float(self.save_size.value))):
            self.message.value = f"saved to {html.escape(self.save_dir.value)}/"
