"""Type hints of the Rust extension (see ``irs_uav/__init__.py`` for the public API)."""

from typing import Any, Dict, List, Optional

__version__: str

def preset(name: str) -> str: ...
def resolve_scenario(kind: str, spec: str, overrides_json: str) -> str: ...
def solve(
    scenario_json: str,
    backend: str,
    baseline_name: str,
    seed: int,
    max_iterations: int,
    tolerance: float,
    method: str,
) -> Dict[str, Any]: ...
def evaluate(
    design: str, is_path: bool, scenario_json: Optional[str], overrides_json: str
) -> Dict[str, Any]: ...
def sweep(
    study: str,
    is_path: bool,
    out: str,
    shard: Optional[str],
    resume: bool,
    backend: str,
) -> str: ...
def merge(dirs: List[str], out: str) -> str: ...
