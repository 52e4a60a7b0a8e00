"""The install is pure Python: the wheel needs no C compiler, and nothing in the project but the compiled step
(scara_gym/native_step.py) reaches MuJoCo's memory around its bindings."""

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _source_copy(dest: Path) -> Path:
    """The project's files (git's list, or the tree without build outputs) copied to ``dest``: the build writes
    its build/ and egg-info there, never into the checkout."""
    listed = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True)
    names = listed.stdout.split() if listed.returncode == 0 else [
        str(p.relative_to(ROOT)) for p in ROOT.rglob("*") if p.is_file()
        and not {".venv", ".git", "build", "results", "runs"} & set(p.relative_to(ROOT).parts)]
    for name in names:
        (dest / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / name, dest / name)
    return dest


def test_the_wheel_is_pure_python_and_builds_without_a_c_compiler(tmp_path):
    src = _source_copy(tmp_path / "src")
    env = {"PATH": "/nonexistent", "CC": "/bin/false", "CXX": "/bin/false", "HOME": str(tmp_path)}
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "--no-build-isolation", "-q",
                    "-w", str(tmp_path)], check=True, env=env, cwd=tmp_path, capture_output=True)
    (wheel,) = tmp_path.glob("*.whl")
    assert wheel.name.endswith("-py3-none-any.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert not [n for n in names if n.endswith((".so", ".pyd", ".c", ".dylib"))]
    assert "scara_gym/vector_env.py" in names
    # the shipped policy travels with the package, in the format that loads without pickle
    shipped = {"scara_policies/__init__.py", "scara_policies/residual-id/policy.json",
               "scara_policies/residual-id/policy.safetensors"}
    assert shipped <= set(names)
    assert not [n for n in names if n.endswith((".zip", ".pkl"))]  # no pickle ships: the safe files are what loads


def test_no_raw_addresses_or_ctypes_in_the_project():
    """MuJoCo's addresses are taken in one module (scara_gym/native_step.py: mj_step's, handed to the kernels);
    nothing else reaches around the bindings. The one other use of ctypes is libc's prctl, which has no Python
    binding (scara_evals/lifeline.py: the pool's processes die with the command)."""
    hits = []
    allowed = {ROOT / "scara_gym" / "native_step.py", ROOT / "scara_evals" / "lifeline.py"}
    for path in ROOT.rglob("*.py"):
        if ".venv" in path.parts or path.name == Path(__file__).name or path in allowed:
            continue
        text = path.read_text()
        hits += [f"{path.relative_to(ROOT)}: {w}" for w in ("_address", "ctypes") if w in text]
    assert not hits


def test_the_baselines_are_not_told_the_drive():
    """Nothing in scara_baselines (its subpackages too) imports the drive (scara_gym.drive, drivetrain), the plant
    that runs it, or a package above it (scara_evals, scara_training): the controllers keep their nominal model."""
    import ast

    hits = []
    for path in (ROOT / "scara_baselines").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [f"{node.module}.{a.name}" for a in node.names] if isinstance(node, ast.ImportFrom) and node.module \
                else []
            hits += [f"{path.name}: {n}" for n in names if n.startswith(("scara_gym.drive", "scara_gym.plant",
                                                                          "scara_evals", "scara_training"))
                     or n in ("scara_gym.drive", "scara_gym.drivetrain")]
    assert not hits
