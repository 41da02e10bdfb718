"""Regenerate the figures shown in the README: python docs/make_figures.py"""

from pathlib import Path

import smocknb
from smocknb.svg import configuration_svg, finite_pattern_svg

out = Path(__file__).parent / "img"
out.mkdir(exist_ok=True)
for name in ("arrow", "braid"):
    p = smocknb.load_pattern(name)
    res = smocknb.close_tangram(p)
    (out / f"{name}_tiled.svg").write_text(finite_pattern_svg(p.tile(4, 3), width=320))
    (out / f"{name}_open.svg").write_text(configuration_svg(res, res.open, tiles=(3, 3), width=320))
    (out / f"{name}_closed.svg").write_text(configuration_svg(res, res.fully_closed, tiles=(3, 3), width=320))
