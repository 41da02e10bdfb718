"""Print the command lines of the README's Quickstart block (first fenced block after '## Quickstart')."""

import re
import sys
from pathlib import Path

text = Path(__file__).resolve().parent.parent.joinpath("README.md").read_text(encoding="utf-8")
m = re.search(r"^## Quickstart\s*$(.*?)^```[a-z]*\n(.*?)^```", text, re.S | re.M)
if not m:
    sys.exit("README.md has no '## Quickstart' section with a fenced code block")
lines = [ln for ln in m.group(2).splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
if len(lines) != 2:
    sys.exit(f"the Quickstart block must hold exactly two command lines; found {len(lines)}")
print("\n".join(lines))
