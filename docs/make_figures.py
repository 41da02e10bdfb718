"""Regenerate the figures shown in the README: python docs/make_figures.py"""

from pathlib import Path

import smocknb
from smocknb.resch import resch_3
from smocknb.svg import configuration_svg, finite_pattern_svg, unit_pattern_svg

out = Path(__file__).parent / "img"
out.mkdir(exist_ok=True)
for name in ("arrow", "braid"):
    p = smocknb.load_pattern(name)
    res = smocknb.close_tangram(p)
    (out / f"{name}_tiled.svg").write_text(finite_pattern_svg(p.tile(4, 3), width=320))
    (out / f"{name}_open.svg").write_text(configuration_svg(res, res.open, tiles=(3, 3), width=320))
    (out / f"{name}_closed.svg").write_text(configuration_svg(res, res.fully_closed, tiles=(3, 3), width=320))

# the RESCH family: unit cell on its grid, open and closed Tangram, and the closing at η = 1/2 (Fig. 6)
for name in ("resch_3", "resch_4", "resch_6"):
    p = smocknb.load_pattern(name)
    res = smocknb.close_tangram(p)
    (out / f"{name}_unit.svg").write_text(unit_pattern_svg(p, width=220))
    (out / f"{name}_open.svg").write_text(configuration_svg(res, res.open, tiles=(3, 3), width=260))
    (out / f"{name}_half.svg").write_text(configuration_svg(res, res.configuration(0.5), tiles=(3, 3), width=260))
    (out / f"{name}_closed.svg").write_text(configuration_svg(res, res.fully_closed, tiles=(4, 4), width=260))
for angle in (90.0, 150.0):
    p = resch_3(angle)
    res = smocknb.close_tangram(p)
    (out / f"resch_3_{angle:g}_open.svg").write_text(configuration_svg(res, res.open, tiles=(3, 3), width=220))
