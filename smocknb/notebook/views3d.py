"""pythreejs 3D views behind one adapter: layers (meshes, line sets, points) in one scene with a fitted
camera and orbit controls, and a picker that shows or hides them.

Traps of the stack handled here: buffers are float32 / uint32; normals are computed in Python (calling
``computeVertexNormals`` from Python throws in the browser with pythreejs 2.4.2); an update replaces a
whole ``BufferAttribute.array`` (assigning single elements does not reach the browser); without orbit
controls aimed at the bounding box the camera does not look at the mesh.
"""

from __future__ import annotations

from typing import Any

import ipywidgets as W
import numpy as np
import pythreejs as p3

from ..geometry.meshops import vertex_normals


def _normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    return vertex_normals(V, F).astype(np.float32)


class SceneView:
    """A pythreejs scene with named layers; ``widget`` is the renderer plus a layer picker."""

    def __init__(self, width: int = 640, height: int = 420, background: str = "#f4f4f2") -> None:
        self.layers: dict[str, Any] = {}
        self.camera = p3.PerspectiveCamera(position=[3, 3, 3], up=[0, 0, 1], fov=40,
                                           children=[p3.DirectionalLight(position=[3, 5, 8], intensity=0.7)])
        self.scene = p3.Scene(children=[self.camera, p3.AmbientLight(intensity=0.45)], background=background)
        self.controls = p3.OrbitControls(controlling=self.camera)
        self.renderer = p3.Renderer(camera=self.camera, scene=self.scene, controls=[self.controls],
                                    width=width, height=height, antialias=True)
        self.picker = W.HBox([])
        self._boxes: dict[str, W.Checkbox] = {}
        self._bounds: list[np.ndarray] = []

    @property
    def widget(self) -> W.VBox:
        return W.VBox([self.picker, self.renderer])

    def _ipython_display_(self) -> None:  # pragma: no cover - display hook
        from IPython.display import display

        display(self.widget)

    def _add(self, name: str, obj: Any, pts: np.ndarray, visible: bool) -> None:
        if name in self.layers:
            self.scene.remove(self.layers[name])
        obj.visible = visible
        self.layers[name] = obj
        self.scene.add(obj)
        self._bounds.append(np.asarray(pts, dtype=np.float64))
        box = W.Checkbox(value=visible, description=name, indent=False, layout=W.Layout(width="auto"))
        box.observe(lambda ch, o=obj: setattr(o, "visible", ch["new"]), names="value")
        self._boxes[name] = box
        self.picker.children = tuple(self._boxes.values())
        self.fit()

    def add_mesh(self, name: str, V: np.ndarray, F: np.ndarray, color: str = "#4a7ab0",
                 colors: np.ndarray | None = None, visible: bool = True, opacity: float = 1.0) -> p3.Mesh:
        V = np.asarray(V, dtype=np.float32)
        F = np.asarray(F, dtype=np.uint32)
        attrs = {"position": p3.BufferAttribute(V, normalized=False),
                 "normal": p3.BufferAttribute(_normals(V, F.astype(np.int64)), normalized=False)}
        kw: dict[str, Any] = {"color": color, "side": "DoubleSide", "shininess": 20}
        if colors is not None:
            attrs["color"] = p3.BufferAttribute(np.asarray(colors, dtype=np.float32), normalized=False)
            kw = {"vertexColors": "VertexColors", "side": "DoubleSide", "shininess": 20}
        if opacity < 1:
            kw.update(transparent=True, opacity=opacity)
        geom = p3.BufferGeometry(attributes=attrs, index=p3.BufferAttribute(F.ravel(), normalized=False))
        mesh = p3.Mesh(geom, p3.MeshPhongMaterial(**kw))
        self._add(name, mesh, V, visible)
        return mesh

    def add_lines(self, name: str, A: np.ndarray, B: np.ndarray, color: str = "#222222",
                  visible: bool = True, colors: np.ndarray | None = None) -> p3.LineSegments:
        """Segments ``A[i]``–``B[i]``; ``colors`` (2 len(A), 3) in [0, 1] colours their ends instead."""
        P = np.empty((2 * len(A), 3), dtype=np.float32)
        P[0::2], P[1::2] = A, B
        attrs = {"position": p3.BufferAttribute(P, normalized=False)}
        mat = p3.LineBasicMaterial(color=color)
        if colors is not None:
            attrs["color"] = p3.BufferAttribute(np.asarray(colors, dtype=np.float32), normalized=False)
            mat = p3.LineBasicMaterial(vertexColors="VertexColors", linewidth=2)
        geom = p3.BufferGeometry(attributes=attrs)
        obj = p3.LineSegments(geom, mat)
        self._add(name, obj, P, visible)
        return obj

    def add_points(self, name: str, P: np.ndarray, color: str = "#111111", size: float = 0.02,
                   visible: bool = True) -> p3.Points:
        P = np.asarray(P, dtype=np.float32)
        geom = p3.BufferGeometry(attributes={"position": p3.BufferAttribute(P, normalized=False)})
        obj = p3.Points(geom, p3.PointsMaterial(color=color, size=size))
        self._add(name, obj, P, visible)
        return obj

    def update_positions(self, name: str, V: np.ndarray, F: np.ndarray | None = None) -> None:
        """Replace a layer's vertex positions (and normals): whole arrays, so the browser sees it."""
        geom = self.layers[name].geometry
        V = np.asarray(V, dtype=np.float32)
        geom.attributes["position"].array = V
        if F is not None and "normal" in geom.attributes:
            geom.attributes["normal"].array = _normals(V, np.asarray(F, dtype=np.int64))

    def fit(self) -> None:
        """Aim the camera at the bounding box of all layers."""
        P = np.concatenate([b.reshape(-1, 3) for b in self._bounds])
        lo, hi = P.min(axis=0), P.max(axis=0)
        c = (lo + hi) / 2
        r = float(np.linalg.norm(hi - lo)) / 2 or 1.0
        self.camera.position = tuple(float(x) for x in c + r * np.array([1.3, -1.6, 1.2]))
        self.controls.target = tuple(float(x) for x in c)
        self.camera.lookAt(tuple(float(x) for x in c))


def pipeline_scene(pipe: Any, width: int = 640, height: int = 420) -> SceneView:
    """One view of what a pipeline has computed: the target with its direction field, the closed Tangram
    (underlay blue, pleat pink), the stitching points on the surface and the preview, each a layer.

    A seamless (RESCH) pipeline shows ``Y^c`` instead of the field, its singularities coloured by index
    (``singularities p/q``; after the cut at their closed points) and the ``seams`` on the surface, one
    colour per seam chain (the fabric view's colours)."""
    view = SceneView(width, height)
    mesh = pipe.target()
    field, cut, prev = pipe.field, pipe.cut, pipe.preview
    st = pipe.status()
    show_target = st.get("cut") != "ready"
    view.add_mesh("target", mesh.V, mesh.F, color="#c9c9c9", visible=show_target, opacity=0.9)
    seamless = getattr(field, "seamless", False)
    if seamless and st["field"] == "ready":  # RESCH: the field's singularities and Y^c on the surface
        from .seamless_views import add_field_singularities

        E = field.yc.edges()
        view.add_lines("Y^c", field.yc.V[E[:, 0]], field.yc.V[E[:, 1]], color="#2ca02c", visible=show_target)
        if show_target:
            add_field_singularities(view, field)
    elif field is not None and st["field"] == "ready":
        from ..geometry.field import face_frames

        fr = face_frames(mesh.V, mesh.F)
        C = mesh.V[mesh.F].mean(axis=1)
        L = 0.35 * np.sqrt(mesh.area / len(mesh.F))
        step = max(1, len(C) // 1500)
        U = fr.to_world(field.U / np.maximum(np.abs(field.U), 1e-12))[::step]
        V = fr.to_world(field.V / np.maximum(np.abs(field.V), 1e-12))[::step]
        view.add_lines("field u", C[::step] - L * U, C[::step] + L * U, color="#c0392b", visible=show_target)
        view.add_lines("field v", C[::step] - L * V, C[::step] + L * V, color="#27ae60", visible=show_target)
        chains = getattr(field, "seam_vertices", ())
        if chains:  # a cylinder or torus: the cut along which the tiling continues through a translation
            a = np.concatenate([mesh.V[c[:-1]] for c in chains])
            b = np.concatenate([mesh.V[c[1:]] for c in chains])
            view.add_lines("seams (cut)", a, b, color="#8e44ad")
    if cut is not None and st["cut"] == "ready":
        pt = cut.tangram
        Y = np.asarray(cut.Y_closed)
        T = pt.closed_triangles
        tris = [Y[T]]
        cols = [np.tile([0.56, 0.72, 0.91], (3 * len(T), 1))]
        for loop in pt.pleat_faces:
            P = Y[pt.vertex_line[loop]]
            c = P.mean(axis=0)
            fan = np.stack([np.broadcast_to(c, P.shape), P, np.roll(P, -1, axis=0)], axis=1)
            tris.append(fan)
            cols.append(np.tile([0.95, 0.72, 0.78], (3 * len(P), 1)))
        V3 = np.concatenate(tris).reshape(-1, 3)
        view.add_mesh("closed Tangram", V3, np.arange(len(V3)).reshape(-1, 3), colors=np.concatenate(cols),
                      visible=prev is None or st["preview"] != "ready")
        E = pt.line_rigid_edges
        view.add_lines("underlay edges", Y[E[:, 0]], Y[E[:, 1]], color="#2f5f9e", visible=False)
        view.add_points("stitching points", Y, size=0.6 * float(np.mean(pipe.open.targets))
                        if pipe.open is not None else 0.02, visible=False)
        if seamless:  # the cones at their closed points and the seams (cut curves), one colour per chain
            from .seamless_views import add_seamless_layers

            add_seamless_layers(view, pipe)
    if prev is not None and st["preview"] == "ready":
        view.add_mesh("preview", prev.V, prev.F, color="#4a7ab0")
    return view


def seamless_scene(nf: Any, cg: Any = None, lm: Any = None, width: int = 640, height: int = 420) -> SceneView:
    """Layers of the seamless half: surface, N-field, singularities coloured by index (red > 0, blue < 0),
    the cut (seam chains) and the semi-regular mesh ``Y^c`` (its edges).

    Parameters
    ----------
    nf : NField ; cg : CutGraph or None ; lm : LatticeMesh or None
    """
    V, F = nf.V, nf.F
    view = SceneView(width=width, height=height)
    view.add_mesh("surface", V, F, color="#c9d6e8")
    c = V[F].mean(axis=1)
    L = 0.35 * float(np.linalg.norm(V[F[:, 0]] - V[F[:, 1]], axis=1).mean())
    X = nf.X if cg is None else cg.X
    segs_a, segs_b = [], []
    for r in range(nf.N):  # the N directions of every face
        d = nf.frames.to_world(X * np.exp(2j * np.pi * r / nf.N))
        segs_a.append(c)
        segs_b.append(c + L * d)
    view.add_lines("field", np.concatenate(segs_a), np.concatenate(segs_b), color="#333333")
    s = nf.singularities
    size = 4 * L
    if len(s):
        pos, neg = s[s[:, 1] > 0, 0], s[s[:, 1] < 0, 0]
        if len(pos):
            view.add_points("singularities +", V[pos], color="#d62728", size=size)
        if len(neg):
            view.add_points("singularities −", V[neg], color="#1f77b4", size=size)
    if cg is not None and cg.seam.any():
        e = nf.edge_v[cg.seam]
        view.add_lines("cut", V[e[:, 0]], V[e[:, 1]], color="#ff7f0e")
    if lm is not None and len(lm.F):
        E = lm.edges()
        view.add_lines("Y^c", lm.V[E[:, 0]], lm.V[E[:, 1]], color="#2ca02c")
    view.fit()
    return view
