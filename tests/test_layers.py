"""The layer list of docs/architecture.md is true: every import inside wormopt points down it."""

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _layers() -> list[str]:
    text = (ROOT / "docs" / "architecture.md").read_text()
    names = re.findall(r"^    wormopt/([a-z_]+)(?:\.py)?\s", text, flags=re.MULTILINE)
    return [n for n in names if n != "conf"]


def _imports(path: Path) -> set[str]:
    """The wormopt subpackages or modules ``path`` imports, at its top or inside functions."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "wormopt":
            parts = node.module.split(".")
            out.update([parts[1]] if len(parts) > 1 else [a.name for a in node.names])
        elif isinstance(node, ast.Import):
            out.update(a.name.split(".")[1] for a in node.names if a.name.startswith("wormopt."))
    return out


def test_every_package_and_top_module_is_in_the_layer_list():
    package = ROOT / "wormopt"
    present = {p.name for p in package.iterdir() if p.is_dir() and (p / "__init__.py").is_file()}
    present |= {p.stem for p in package.glob("*.py") if p.stem != "__init__"}
    assert present == set(_layers())


def test_every_import_points_down_the_layer_list():
    order = {name: i for i, name in enumerate(_layers())}
    upward = []
    for path in sorted((ROOT / "wormopt").rglob("*.py")):
        rel = path.relative_to(ROOT / "wormopt").parts
        if rel == ("__init__.py",):
            continue  # the package itself imports its lowest layers only (version, determinism)
        layer = rel[0].removesuffix(".py")
        for target in _imports(path) - {layer}:
            if order[target] > order[layer]:
                upward.append(f"{path.relative_to(ROOT)} imports wormopt.{target}")
    assert upward == []


# below runs/ the work takes typed parts (wormopt/runs/parts.py); these are the places that turn the composed
# config into them: config/ types it, the model reads its physics sections, the record digests it into the run's
# identity (its setting and keys) and the logs' header
READS_THE_COMPOSED_CONFIG = {"config", "model/params.py", "record/settings.py", "record/record.py", "record/files.py"}
TYPED_LAYERS = ("simulator", "mcap", "viz", "record", "env", "search", "calibrate", "training", "design", "codesign")


def _composed_config_readers(path: Path) -> list[str]:
    """Functions of ``path`` that take the composed config: a parameter named ``cfg`` or typed WormoptConf."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for arg in [*node.args.posonlyargs, *node.args.args, *node.args.kwonlyargs]:
                annotation = ast.unparse(arg.annotation) if arg.annotation is not None else ""
                if arg.arg == "cfg" or "WormoptConf" in annotation or "DictConfig" in annotation:
                    found.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name}({arg.arg})")
    return found


def test_below_the_task_layer_only_the_config_model_and_record_read_the_composed_config():
    readers = []
    for layer in TYPED_LAYERS:
        for path in sorted((ROOT / "wormopt" / layer).rglob("*.py")):
            rel = path.relative_to(ROOT / "wormopt").as_posix()
            if rel.split("/")[0] not in READS_THE_COMPOSED_CONFIG and rel not in READS_THE_COMPOSED_CONFIG:
                readers += _composed_config_readers(path)
    assert readers == []
    # the check finds what it looks for: the task layer's functions take cfg
    assert any("run(cfg)" in r for r in _composed_config_readers(ROOT / "wormopt" / "runs" / "train_task.py"))
