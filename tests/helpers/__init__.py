"""What several test modules share: drivers, scenes and builders (``from helpers.<part> import ...``).

``tests/`` is on ``sys.path`` (``pythonpath`` in pyproject.toml's ``[tool.pytest.ini_options]``), so a test
module imports these, never another test module (tests/suite/test_imports.py checks it). Fixtures stay in
tests/conftest.py. The submodules import only what their part needs: helpers.navigator stays free of
pybullet, mcap and matplotlib (tests/stack/test_navigator.py checks it in a fresh process)."""

from __future__ import annotations

from pathlib import Path

#: the repository's root folder
REPO = Path(__file__).resolve().parents[2]
