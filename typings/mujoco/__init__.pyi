# A compiled module without type stubs: every member is Any to the type checker (pyproject.toml
# [tool.pyright]); kinteach's own code around it stays checked.
from typing import Any

def __getattr__(name: str) -> Any: ...
