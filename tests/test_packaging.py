"""What a user installs: one top-level package, every subpackage and every
kernel and shader source in the wheel, the folders importable only as parts
of tetsprite, and nothing heavy loaded by `import tetsprite`."""
import pathlib
import subprocess
import sys
import zipfile

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
FOLDERS = {"tetsprite": "tetsprite", "kernels": "tetsprite/kernels", "sorter": "tetsprite/sorter",
           "renderer": "tetsprite/renderer", "bench": "tetsprite/bench"}


def _python(code, cwd):
    return subprocess.run([sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True,
                          timeout=120)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp("wheel")
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps",
                        "-q", "-w", str(out), str(ROOT)], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    (whl,) = out.glob("tetsprite-*.whl")
    return zipfile.ZipFile(whl)


def _expected_files(suffixes):
    for folder, inside in FOLDERS.items():
        for p in (ROOT / folder).rglob("*"):
            if p.suffix in suffixes and "__pycache__" not in p.parts and "results" not in p.parts \
                    and "cache" not in p.parts and "build" not in p.parts:
                yield inside + "/" + p.relative_to(ROOT / folder).as_posix()


@pytest.mark.slow
def test_wheel_holds_every_subpackage_and_source(wheel):
    names = set(wheel.namelist())
    missing = [f for f in _expected_files({".py", ".cl", ".h", ".glsl", ".c", ".typed"})
               if f not in names]
    assert not missing, missing
    for must in ("tetsprite/kernels/bfs.cl", "tetsprite/kernels/common.h",
                 "tetsprite/renderer/shaders/tet.glsl", "tetsprite/sorter/readers/__init__.py",
                 "tetsprite/py.typed", "tetsprite/bench/kahn.c", "tetsprite/cli/__init__.py"):
        assert must in names, must


@pytest.mark.slow
def test_wheel_installs_one_top_level_name(wheel):
    tops = {n.split("/")[0] for n in wheel.namelist()}
    assert tops == {"tetsprite", next(t for t in tops if t.endswith(".dist-info"))}
    info = next(n for n in wheel.namelist() if n.endswith("top_level.txt"))
    assert wheel.read(info).decode().split() == ["tetsprite"]
    entry = next(n for n in wheel.namelist() if n.endswith("entry_points.txt"))
    assert "tetsprite = tetsprite.cli:main" in wheel.read(entry).decode()


@pytest.mark.parametrize("folder", ["sorter", "renderer", "kernels", "bench"])
def test_folders_are_not_importable_under_their_own_names(folder):
    r = _python(f"import {folder}", cwd=ROOT)
    assert r.returncode != 0 and f"import it as `tetsprite.{folder}`" in r.stderr


def test_a_checkout_loads_each_module_once():
    code = ("import sys, tetsprite.sorter, tetsprite.renderer.transfer, tetsprite.cli; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('sorter', 'renderer', 'kernels', 'bench')))")
    r = _python(code, cwd=ROOT)
    assert r.returncode == 0 and r.stdout.strip() == "[]", r.stderr


def test_import_tetsprite_loads_neither_gl_nor_opencl(tmp_path):
    code = ("import sys, tetsprite; tetsprite.TetMesh; tetsprite.Camera; tetsprite.cli; "
            "print([m for m in ('moderngl', 'pyopencl', 'glcontext') if m in sys.modules])")
    r = _python(code, cwd=tmp_path)
    assert r.returncode == 0 and r.stdout.strip() == "[]", r.stderr


def test_version_and_root_exception():
    import tetsprite
    from tetsprite.renderer.context import GLError, GLUnavailableError
    from tetsprite.sorter.errors import KernelBuildError, MeshError, NoDeviceError
    r = subprocess.run([sys.executable, "-m", "tetsprite", "--version"], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.strip() == f"tetsprite {tetsprite.__version__}"
    for exc in (MeshError, NoDeviceError, KernelBuildError, GLError, GLUnavailableError):
        assert issubclass(exc, tetsprite.TetspriteError), exc
    assert issubclass(MeshError, ValueError) and issubclass(NoDeviceError, RuntimeError)


def test_sort_and_info_never_import_gl(tmp_path):
    import meshio

    from tetsprite.sorter import grid_tets
    pts, tets = grid_tets(3)
    path = tmp_path / "g.vtu"
    meshio.write(str(path), meshio.Mesh(pts, [("tetra", tets)], point_data={"f": pts[:, 0]}))
    code = ("import sys; from tetsprite.cli import main; "
            f"assert main(['sort', {str(path)!r}, '--view', '1,2,3', '--backend', 'numpy']) == 0; "
            f"assert main(['info', {str(path)!r}]) == 0; "
            "print([m for m in ('moderngl', 'glcontext') if m in sys.modules])")
    r = _python(code, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1] == "[]"


def _is_module(dotted):
    parts = dotted.split(".")
    for folder, inside in FOLDERS.items():
        top = inside.split("/")
        if parts[:len(top)] == top:
            rest = ROOT / folder / pathlib.Path(*parts[len(top):]) if len(parts) > len(top) \
                else ROOT / folder
            return rest.with_suffix(".py").is_file() or (rest / "__init__.py").is_file()
    return False


def _module_imports():
    """{module: set of tetsprite modules it imports at module level}, from the source."""
    import ast
    graph = {}
    for folder, inside in FOLDERS.items():
        for path in (ROOT / folder).rglob("*.py"):
            if "results" in path.parts or "cache" in path.parts:
                continue
            rel = path.relative_to(ROOT / folder).with_suffix("")
            parts = inside.split("/") + [p for p in rel.parts if p != "__init__"]
            name = ".".join(parts)
            pkg = parts if path.name == "__init__.py" else parts[:-1]
            deps = set()
            for node in ast.parse(path.read_text()).body:      # module level only
                if isinstance(node, ast.ImportFrom):
                    base = pkg[:len(pkg) - node.level + 1] if node.level else []
                    mod = ".".join(base + ([node.module] if node.module else []))
                    if node.level or (node.module or "").startswith("tetsprite"):
                        # `from pkg import submodule` loads the submodule; the package
                        # itself counts only when a name is taken from its __init__
                        subs = {f"{mod}.{a.name}" for a in node.names}
                        deps.update(subs)
                        if not all(_is_module(x) for x in subs):
                            deps.add(mod)
                elif isinstance(node, ast.Import):
                    deps.update(a.name for a in node.names if a.name.startswith("tetsprite"))
            graph[name] = deps
    return {k: {d for d in v if d in graph and d != k} for k, v in graph.items()}


def test_no_import_cycles():
    graph = _module_imports()
    assert "tetsprite.sorter.sort" in graph and "tetsprite.renderer.draw" in graph
    state, stack = {}, []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for d in sorted(graph[m]):
            if state.get(d) == 1:
                pytest.fail("import cycle: " + " -> ".join(stack[stack.index(d):] + [d]))
            if d not in state:
                visit(d)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)


def test_the_sorter_never_imports_the_renderer():
    graph = _module_imports()
    for m, deps in graph.items():
        if m.startswith("tetsprite.sorter"):
            assert not any(d.startswith("tetsprite.renderer") for d in deps), (m, deps)
