"""Write the tutorial notebooks (outputs stripped): python docs/make_notebooks.py"""

from pathlib import Path

import nbformat as nbf

md, code = nbf.v4.new_markdown_cell, nbf.v4.new_code_cell
OUT = Path(__file__).resolve().parent.parent / "notebooks"

NOTEBOOKS = {
    "00_quickstart": [
        md("""# 00 · Quickstart: from a surface to a smocking pattern

**What this teaches.** The whole pipeline in a dozen cells: pick a surface and a smocking pattern, compute
the pattern that smocks into that surface, look at it in 3D, change a control, re-run, save the files.

**Paper.** *Fabric Tessellation* (SIGGRAPH 2024), Sec. 3 (overview) and Fig. 3."""),
        code("""import smocknb
from smocknb.notebook import PipelinePanel

pipe = smocknb.Pipeline(mesh="builtin:saddle", pattern="arrow", field__lines=120, preview__subdivisions=1)
pipe"""),
        md("Run every stage. Each result is cached; the table shows each stage's status."),
        code("""pipe.run(until="preview")
pipe"""),
        md("The target surface with its direction field, the closed Tangram (underlay faces blue, pleat faces pink) and the preview of the smocked fabric, as layers of one 3D view — tick the boxes to switch."),
        code("""from smocknb.notebook import pipeline_scene

scene = pipeline_scene(pipe)
scene.widget"""),
        md("The fabric pattern to print (numbers mark the stitching lines; in the files it is at true scale):"),
        code("""from IPython.display import SVG
from smocknb.export import pattern_dict, pattern_svg

SVG(pattern_svg(pattern_dict(pipe, 100.0), "arrow on the saddle"))"""),
        code("""print(pipe.optimize)
print(pipe.preview)"""),
        md("""## The panel

Everything above, as controls: change the pattern or the density, press **Run all** (or a stage's Run),
then **Save files**. Changing a control marks the stages after it stale; nothing recomputes until you run."""),
        code("""panel = PipelinePanel(pipe)
panel.widget"""),
        md("The same from Python (this is what the buttons do):"),
        code("""panel.controls["field"]["lines"].value = 80
print(pipe.status())
panel.run_all()
print(pipe.status(), pipe.cut.n_lines)"""),
        code("""panel.save_dir.value = "smocknb-out-quickstart"
panel.save_button.click()
panel.message.value"""),
        md("Now change a control — here the pleat weight — and press **Run all** in the panel above: the stale stages recompute."),
        code("""panel.controls["optimize"]["w_pleat"].value = 60.0
pipe.status()"""),
        md("To see **Stop** at work, ask for a long optimization (a tolerance it cannot reach), press **Run all** and then **Stop**: the result so far is kept and marked as stopped."),
        code("""panel.controls["optimize"]["schedule"].value = "custom"
panel.controls["optimize"]["max_outer"].value = 5000
panel.controls["optimize"]["tolerance"].value = 1e-14"""),
    ],
    "02_field_and_parameterization": [
        md("""# 02 · Direction field and parameterization

**What this teaches.** How smocknb maps the tiled closed Tangram onto a surface: a pair of orthogonal,
unit, curl-free vector fields is integrated into a near-isometric parameterization (u, v), and why
isometric beats conformal for smocking (Fig. 30).

**Paper.** Sec. 5.2.3 and App. C (Alg. 2)."""),
        code("""import numpy as np
import smocknb
from smocknb.notebook import distortion_figure, pipeline_scene

pipe = smocknb.Pipeline(mesh="builtin:hemisphere", pattern="leaf", field__lines=150)
pipe.run(until="field")
pipe.field"""),
        md("Red and green glyphs are the two fields; the parameterization's gradients follow them."),
        code("""pipeline_scene(pipe).widget"""),
        code("""fig = distortion_figure(pipe.field)"""),
        md("Rotating the field rotates the tiling on the surface; the distortion stays the same."),
        code("""for angle in (0.0, 30.0):
    p = smocknb.Pipeline(mesh="builtin:hemisphere", pattern="leaf", field__lines=150, field__rotation=angle)
    p.run(until="field")
    d = p.field.distortion
    print(f"rotation {angle:4.0f}°: area distortion {d.area_mean:.3f}, angle distortion {d.angle_mean:.3f}, "
          f"{p.field.n_lines} lines inside")"""),
        md("A closed surface needs singularities, which translational patterns cannot have: smocknb says so."),
        code("""import trimesh
from smocknb.mesh import clean_mesh

s = trimesh.creation.icosphere(subdivisions=2)
try:
    smocknb.Pipeline(mesh=clean_mesh(s.vertices, s.faces, name="sphere"), pattern="arrow").run(until="field")
except smocknb.SmockError as exc:
    print(exc)"""),
    ],
    "03_cut_open_optimize": [
        md("""# 03 · Cut, open, optimize

**What this teaches.** How the pulled-back closed Tangram becomes a sewable pattern: the whole pattern's
Tangram is cropped to the surface (cut), laid out as the regular open pattern (open), then optimized so that
its closed configuration reproduces the surface while the pleats stay regular.

**Paper.** Sec. 5.2.4, 5.3 (Eqs. 2, 3, 5), Fig. 15, Fig. 16."""),
        code("""import smocknb
from smocknb.notebook import energy_figure

pipe = smocknb.Pipeline(mesh="builtin:saddle", pattern="box", field__lines=120)
pipe.run(until="open")
print(pipe.cut)
print(pipe.open)"""),
        md("Optimize, watching the outer iterations as they come (the panel draws a progress bar from them):"),
        code("""for snap in pipe.iterate_optimize():
    if snap.iteration % 10 == 0:
        print(f"{snap.iteration:3d}  E_shape {snap.E_shape:.2e}  E_pleat {snap.E_pleat:.3f}  w_p {snap.w_pleat:.3g}")
pipe.optimize"""),
        code("""fig = energy_figure(pipe.optimize)"""),
        md("Anyone can check the result from the pattern file alone: E_shape recomputed from `pattern.json`."),
        code("""from smocknb.export import e_shape_from_pattern, pattern_dict

data = pattern_dict(pipe, 1.0)
print(e_shape_from_pattern(data), pipe.optimize.E_shape)"""),
        md("A half-closed start (Fig. 16) gives smaller pleats, the authors' schedule decays the pleat weight faster:"),
        code("""for params in ({"open__eta": 0.5}, {"optimize__schedule": "authors"}):
    p = smocknb.Pipeline(mesh="builtin:saddle", pattern="box", field__lines=120, **params)
    p.run(until="optimize")
    print(params, f"E_shape {p.optimize.E_shape:.2e}", p.optimize.iterations, "iterations")"""),
    ],
    "04_preview_and_export": [
        md("""# 04 · Preview and export

**What this teaches.** The preview of the smocked fabric (ARAP from the flat fabric to the closed
Tangram, pleats popping to the chosen side) and the files for printing, engraving and sharing.

**Paper.** Sec. 6, Fig. 20."""),
        code("""import smocknb
from smocknb.notebook import pipeline_scene

pipe = smocknb.Pipeline(mesh="builtin:bump", pattern="arrow", field__lines=120, preview__subdivisions=1)
pipe.run(until="preview")
pipe.preview"""),
        code("""pipeline_scene(pipe).widget"""),
        md("Pleats to the back instead: only the preview is recomputed."),
        code("""pipe.set_params(preview__side="back")
print(pipe.status())
pipe.run(until="preview")
print(pipe.preview.metrics["pleat_height_mean"])"""),
        md("The files: pattern (JSON, SVG, PDF, DXF), closed Tangram, preview (OBJ, GLB, offline HTML), report."),
        code("""from pathlib import Path
from smocknb.export import write_design

report = write_design(pipe, "smocknb-out-04", size_mm=180)
sorted(p.name for p in Path("smocknb-out-04").iterdir())"""),
    ],
    "05_your_own_mesh": [
        md("""# 05 · Your own mesh

**What this teaches.** Loading your own surface (OBJ, OFF, PLY, STL), what the loader checks and repairs,
and what it refuses — with the message that says how to fix it. Upload a file with the widget or give a path.

**Paper.** Sec. 5.1 (input)."""),
        code("""import numpy as np
import smocknb
from smocknb.mesh import builtin_mesh, load_mesh, save_obj

# stand-in for your file: a wavy sheet written to disk
m = builtin_mesh("wavy", resolution=16)
save_obj("my_surface.obj", m.V, m.F)
mesh = load_mesh("my_surface.obj")
print(mesh, mesh.topology(), mesh.cleaning)"""),
        code("""import ipywidgets as W

upload = W.FileUpload(accept=".obj,.off,.ply,.stl", multiple=False, description="mesh file")

def on_upload(change):
    for f in change["new"]:
        Path_ = __import__("pathlib").Path
        Path_(f["name"]).write_bytes(bytes(f["content"]))
        print(load_mesh(f["name"]))

upload.observe(on_upload, names="value")
upload"""),
        md("Problems get one line each:"),
        code("""for bad in ("missing.obj", "builtin:sadle"):
    try:
        load_mesh(bad)
    except smocknb.SmockError as exc:
        print(exc)
V = np.concatenate([m.V, m.V + [5, 0, 0]])
F = np.concatenate([m.F, m.F + len(m.V)])
try:
    smocknb.mesh.clean_mesh(V, F, name="two pieces")
except smocknb.SmockError as exc:
    print(exc)"""),
        code("""pipe = smocknb.Pipeline(mesh=mesh, pattern="braid", field__lines=100)
pipe.run(until="optimize")
print(pipe.optimize)"""),
    ],
    "06_pipeline_panel": [
        md("""# 06 · The pipeline panel

**What this teaches.** The Pipeline object behind the panel: parameters named `stage__name`, generated
controls with their limits, the status of each stage, what goes stale when, running a stage, stopping the
optimization, readable errors.

**Paper.** The pipeline of Fig. 3 (Sec. 3)."""),
        code("""import smocknb
from smocknb.notebook import PipelinePanel, doctor

doctor()"""),
        code("""pipe = smocknb.Pipeline(mesh="builtin:hyperboloid", pattern="heart", field__lines=80, preview__subdivisions=1)
panel = PipelinePanel(pipe)
panel.widget"""),
        md("Controls come from each stage's parameter metadata, so their limits are the validator's:"),
        code("""w = panel.controls["field"]["lines"]
print(type(w).__name__, w.min, w.max, w.tooltip)
try:
    pipe.set_params(field__lines=1)
except smocknb.SmockError as exc:
    print(exc)"""),
        code("""panel.run_all()
print(pipe.status())
panel.controls["optimize"]["w_pleat"].value = 50.0
print(pipe.status())"""),
        md("An error from a stage appears in the panel as a message, not a traceback:"),
        code("""panel.pattern.value = "flower"
panel.run("closing"); panel.run("field")
print(panel.message.value)"""),
    ],
    "07_pattern_designer": [
        md("""# 07 · Pattern designer and forward preview

**What this teaches.** Designing your own unit smocking pattern by clicking grid points, seeing its Tangram,
its closing and whether it is well-constrained (Remark B.1, with the reason when it is not), saving it, and
previewing the flat pattern smocked (the forward problem of Ren et al. 2024).

**Paper.** Sec. 4 (Def. 4.1–4.3), App. B (Remark B.1, Fig. 28), Fig. 9."""),
        code("""from smocknb.notebook import PatternDesigner

designer = PatternDesigner("braid")
designer.widget"""),
        md("Click a point to add it to the current line (its number is the stitching order), click it again to remove it, click another line's point to edit that line. The same from Python:"),
        code("""designer.new_line.click()
for p in [(0, 0), (1, 0)]:
    designer.click(*p)
print(designer.verdict.value)
designer.delete_line.click()
print(designer.verdict.value)"""),
        code("""designer.save("my_pattern.json")
designer.save("my_pattern.usp")"""),
        md("The smocked result of the flat pattern, tiled 6 × 6 (compare Fig. 9):"),
        code("""from smocknb.forward import preview_pattern
from smocknb.notebook import SceneView

fp = preview_pattern(designer.pattern(), (6, 6), subdivisions=1)
view = SceneView()
view.add_mesh("smocked braid", fp.V, fp.F)
view.widget"""),
    ],
    "08_seamless_parameterization": [
        md("""# 08 · Seamless parameterization: N-fields, singularities, the cut and the lattice mesh Y^c

**What this teaches.** How a surface that is not a disk — a closed ball, a torus, a shell with holes — gets
a direction field with N-fold symmetry and its singularities, a cut that opens it into a disk, an
integer-grid map whose seams match exactly, and the semi-regular mesh `Y^c` pulled back from the lattice.
This is the parameterization half of seamless smocking; the rotational patterns that smock it are a
separate part of the library.

**Paper.** Sec. 5.2.2–5.2.4, App. C (Alg. 1), Figs. 12 and 7."""),
        code("""import numpy as np
import trimesh

from smocknb.geometry.cutgraph import cut_graph
from smocknb.geometry.latticemesh import lattice_mesh
from smocknb.geometry.nrosy import nfield
from smocknb.geometry.seamless import seamless_map

ball = trimesh.creation.icosphere(subdivisions=3)
ring = trimesh.creation.torus(1.0, 0.4, major_sections=40, minor_sections=16)
# a shell with three holes: a sphere with three caps removed
c = ball.triangles_center
keep = np.all([np.linalg.norm(c - p, axis=1) > 0.45 for p in ([0, 0, 1], [1, 0, 0], [0, -1, 0])], axis=0)
shell = trimesh.Trimesh(ball.vertices, ball.faces[keep], process=True)
surfaces = {"ball": ball, "torus": ring, "shell with holes": shell}
{k: (len(m.faces), m.euler_number) for k, m in surfaces.items()}"""),
        md("""## 1. N-fields and their singularities

The field is the smoothest unit PolyVector field; its singularities have indices k/N, and on a closed surface
they add up to the Euler characteristic χ exactly (Poincaré–Hopf)."""),
        code("""fields = {}
for name, m in surfaces.items():
    nf = nfield(np.asarray(m.vertices), np.asarray(m.faces), 4)
    fields[name] = nf
    r = nf.report()
    print(f"{name:>17}: χ = {m.euler_number:2d}, {r['singularities']} singularities {r['indices']}, "
          f"index sum {r['index_sum']:.0f}")"""),
        md("""## 2. The cut and the seamless map

The cut passes through every singularity, cuts the torus's two loops and joins the shell's holes; the cut
surface is a disk. Across every seam the two sides differ by a rotation by a multiple of 90° and an integer
translation, exactly."""),
        code("""maps = {}
for name, nf in fields.items():
    cg = cut_graph(nf)
    h = 0.8 * float(np.linalg.norm(nf.V[nf.F[:, 0]] - nf.V[nf.F[:, 1]], axis=1).mean())
    sm = seamless_map(nf, cg, h)
    maps[name] = (cg, sm)
    print(f"{name:>17}: {len(cg.chains)} seams, flipped triangles {sm.flipped}, seam residual "
          f"{sm.seam_residual:.1e}, closure residual {sm.closure_residual:.1e}, "
          f"integers off by {sm.integer_residual:.1e}")"""),
        md("""## 3. The lattice mesh Y^c

Each lattice point is found once, cells are joined across the seams; singular points have valence 3 (index
+1/4) or 5 (−1/4)."""),
        code("""meshes = {}
for name, nf in fields.items():
    cg, sm = maps[name]
    lm = lattice_mesh(nf, cg, sm)
    meshes[name] = lm
    r = lm.report(nf.V, nf.F)
    print(f"{name:>17}: {r['faces']} quads, flipped {r['flipped_faces']}, edge-length spread "
          f"{r['edge_length_spread']:.2f}, angle deviation {r['angle_deviation_deg']:.1f}°, singular valences "
          f"{sorted({s['valence'] for s in r['singular_vertices']})}")"""),
        md("The field, its singularities (red: positive index, blue: negative), the cut and Y^c as layers (tick the boxes):"),
        code("""from smocknb.notebook.views3d import seamless_scene

name = "torus"
view = seamless_scene(fields[name], maps[name][0], meshes[name])
view.widget"""),
        md("""## 4. Translational patterns need a disk (for now)

A translational pattern has no rotational symmetry to absorb singularities: on a closed ball it is refused,
with the reason."""),
        code("""import smocknb
from smocknb.errors import MeshError
from smocknb.mesh import clean_mesh

try:
    smocknb.Pipeline(mesh=clean_mesh(ball.vertices, ball.faces, name="ball"), pattern="arrow").run(until="field")
except MeshError as e:
    print(e)"""),
    ],
    "09_seamless_smocking": [
        md("""# 09 · Seamless smocking: RESCH patterns on a sphere and on a Pringle with a singularity

**What this teaches.** How a rotational (RESCH) pattern smocks a surface that a translational pattern cannot
cover: the field stage builds an N-field (N from the pattern's symmetry), its cut graph, an integer-grid map and
the semi-regular mesh `Y^c`; the cut stage lays the closed Tangram `X^c` on `Y^c` and opens it into `X^o`, with
half pleat faces along the seams and a gap at every singularity; optimize runs the shared solver with
`E_seam` (Eqs. 4a–4c); the preview merges the seams so ARAP sees one surface.

The meshes are small so the notebook runs in well under a minute; raise `field__lines` for a real design."""),
        code("""import warnings

import numpy as np
import trimesh
from IPython.display import HTML, SVG, display

import smocknb
from smocknb.export import mm_per_unit, pattern_dict, pattern_svg
from smocknb.mesh import Mesh, builtin_mesh
from smocknb.validity import check_seamless_pattern
from smocknb.viewer import mesh_html

ball = trimesh.creation.icosphere(subdivisions=3)
sphere = Mesh(np.asarray(ball.vertices), np.asarray(ball.faces), name="sphere")
pringle = builtin_mesh("saddle", 16)"""),
        md("""## 1. A sphere with RESCH-4

On a sphere the field needs singularities whose indices add up to χ = 2: with N = 4, eight cones of index
1/4. The cut passes through all of them; the fabric is one piece."""),
        code("""pipe = smocknb.Pipeline(mesh=sphere, pattern="resch_4", field__lines=100, preview__subdivisions=1)
pipe.run(until="cut")
print(pipe.field)
print(pipe.cut)"""),
        code("""with warnings.catch_warnings():
    warnings.simplefilter("ignore", RuntimeWarning)
    pipe.run(until="optimize")
pipe.optimize"""),
        md("""RESCH-4 opened to 90° puts every stitching line along the sides of its pleat square, through the
neighbouring lines' points: the crossing test counts those touches, so the design may report
`converged = False` even where `E_shape` meets its tolerance — read the rows above, they say which."""),
        md("""## 2. A Pringle with one singularity, RESCH-3

A disk needs no singularity, but one can be asked for: `field__singularity=-1` puts a cone of index −1/3 near
the middle. A negative cone opens into more than 2π of fabric, which would overlap itself: the cut adds a
lattice ray from the cone, and the fabric comes in two pieces whose seams are sewn first."""),
        code("""pr = smocknb.Pipeline(mesh=pringle, pattern="resch_3", field__lines=100, field__singularity=-1,
                      preview__subdivisions=1)
with warnings.catch_warnings():
    warnings.simplefilter("ignore", RuntimeWarning)
    pr.run(until="preview")
print(pr.cut)
pr.optimize"""),
        code("""pr.preview.metrics"""),
        code("""display(HTML(mesh_html(np.asarray(pr.preview.V), np.asarray(pr.preview.F), title="Pringle, RESCH-3")))"""),
        md("""## 3. The scene: singularities, seams and fabric pieces

`pipeline_scene` shows, for a seamless design, the singularities at their closed points (one layer per
index, reds positive, blues negative), the seams on the surface (one colour per seam chain) next to the
closed Tangram and the preview; the check boxes show or hide each layer. The fabric view colours every
piece and draws both sides of every seam in its chain's colour, labelled `S k a` / `S k b` — the sides to
sew together. `PipelinePanel(pr)` shows the same views in its tabs."""),
        code("""from smocknb.notebook import pipeline_scene
from smocknb.notebook.seamless_views import seamless_fabric_svg

view = pipeline_scene(pr)
print(sorted(view.layers))
view"""),
        code("""display(SVG(seamless_fabric_svg(pr)))"""),
        md("""## 4. The pattern file and an independent check

`pattern.json` carries the fabric pieces, the seams with their rotations and the singularities;
`check_seamless_pattern` reads nothing but that file (and the target mesh) and recomputes `E_shape`, the
distance of the closed points to the surface, the seam lengths and the overlaps inside each piece."""),
        code("""scale = mm_per_unit(pr.target().V, 200.0)
data = pattern_dict(pr, scale)
print(data["singularities"], "pieces:", len(set(data["fabric"]["pieces"])))
check = check_seamless_pattern(data, pr.target().V, pr.target().F)
{k: check[k] for k in ("E_shape", "surface_distance", "seam_length_error", "seam_chain_error",
                       "piece_overlap_fraction", "faces_across_pieces", "ok")}"""),
        code("""display(SVG(pattern_svg(data, "RESCH-3 on a Pringle with one singularity")))"""),
    ],
}

for name, cells in NOTEBOOKS.items():
    nb = nbf.v4.new_notebook()
    nb.cells = cells
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.metadata["language_info"] = {"name": "python"}
    nbf.write(nb, OUT / f"{name}.ipynb")
print("wrote", ", ".join(NOTEBOOKS))
