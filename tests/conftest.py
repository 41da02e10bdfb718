import pytest

from smocknb import close_tangram, load_pattern

PAPER_PATTERNS = ["arrow", "leaf", "braid", "heart", "box", "brick", "twisted_square", "diamond"]


@pytest.fixture(scope="session")
def closed():
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = close_tangram(load_pattern(name))
        return cache[name]

    return get
