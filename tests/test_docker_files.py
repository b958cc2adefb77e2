"""docker/: static checks (this machine has no Docker engine).

The compose file parses, references existing build contexts, Dockerfiles and services, has
the `sim` and `px4` profiles; the GCS image installs the project with `make setup`, the same
target and pip commands `make test` runs, so the install path is exercised here anyway.
"""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
DOCKER = REPO / "docker"
COMPOSE = DOCKER / "compose.yml"


def compose() -> dict:
    return yaml.safe_load(COMPOSE.read_text())


def dockerfile_instructions(path: Path) -> list[tuple[str, str]]:
    """(INSTRUCTION, arguments) with line continuations joined and comments dropped."""
    out: list[tuple[str, str]] = []
    buf = ""
    for raw in path.read_text().splitlines():
        line = raw.strip()
        if not buf and (not line or line.startswith("#")):
            continue
        if line.endswith("\\"):
            buf += line[:-1] + " "
            continue
        buf += line
        word, _, rest = buf.partition(" ")
        out.append((word.upper(), rest.strip()))
        buf = ""
    return out


def makefile_recipe(target_regex: str) -> list[str]:
    lines = (REPO / "Makefile").read_text().splitlines()
    for i, line in enumerate(lines):
        if re.match(target_regex, line):
            recipe = []
            for body in lines[i + 1:]:
                if not body.startswith("\t"):
                    break
                recipe.append(body.strip())
            return recipe
    raise AssertionError(f"no Makefile target matching {target_regex}")


def test_compose_parses_and_has_profiles():
    c = compose()
    services = c["services"]
    profiles = {p for s in services.values() for p in s.get("profiles", [])}
    assert {"sim", "px4"} <= profiles
    for name, svc in services.items():
        assert svc.get("profiles"), f"service {name} must belong to a profile"


@pytest.mark.parametrize("profile", ["sim", "px4"])
def test_each_profile_has_a_vehicle_and_a_gcs_sharing_its_network(profile):
    services = compose()["services"]
    members = {n: s for n, s in services.items() if profile in s.get("profiles", [])}
    gcs = [s for s in members.values() if s.get("command", [None])[0] == "gcs"]
    assert len(gcs) == 1, f"profile {profile}: one GCS service"
    mode = gcs[0]["network_mode"]
    assert mode.startswith("service:")
    vehicle = mode.split(":", 1)[1]
    assert vehicle in members, f"{mode} names no service in profile {profile}"
    ports = members[vehicle]["ports"]
    assert "8000:8000" in ports and "14550:14550/udp" in ports
    assert vehicle in gcs[0].get("depends_on", [])
    # The GCS listens where PX4 SITL (and our simulator) send the offboard stream.
    cmd = gcs[0]["command"]
    assert cmd[cmd.index("--connect") + 1] == "udpin://0.0.0.0:14540"


def test_build_contexts_dockerfiles_and_copy_sources_exist():
    for name, svc in compose()["services"].items():
        build = svc.get("build")
        if build is None:
            continue
        context = (DOCKER / build["context"]).resolve()
        assert context.is_dir(), f"{name}: build context {context} missing"
        dockerfile = context / build.get("dockerfile", "Dockerfile")
        assert dockerfile.is_file(), f"{name}: {dockerfile} missing"
        for instr, argtext in dockerfile_instructions(dockerfile):
            if instr not in ("COPY", "ADD"):
                continue
            args = [a for a in shlex.split(argtext) if not a.startswith("--")]
            for src in args[:-1]:
                assert (context / src).exists(), f"{dockerfile.name}: COPY source {src} missing"


def test_gcs_image_context_keeps_what_make_setup_needs():
    ignore = (DOCKER / "Dockerfile.dockerignore").read_text().splitlines()
    kept = {ln[1:] for ln in ignore if ln.startswith("!")}
    assert "*" in ignore  # whitelist: venvs, out/, .git never enter the image
    for needed in ("pyproject.toml", "Makefile", "README.md", "airframe", "gcs", "sim_bridge",
                   "firmware_params"):
        assert needed in kept, f"{needed} excluded from the image"
        assert (REPO / needed).exists(), f"{needed} missing from the repository"
    # pyproject's packages and data files are all inside the kept paths.
    py = (REPO / "pyproject.toml").read_text()
    assert 'readme = "README.md"' in py


def test_gcs_image_context_keeps_the_install_targets_prerequisites():
    """`make setup` in the image needs every file its target depends on (setup.py and the
    kernels' C source were once missing from the context: make stops at a missing one)."""
    ignore = (DOCKER / "Dockerfile.dockerignore").read_text().splitlines()
    kept = {ln[1:] for ln in ignore if ln.startswith("!")}
    m = re.search(r"^\$\(VENV\)/\.installed: ([^|]*)\|", (REPO / "Makefile").read_text(), re.M)
    assert m, "the install target's prerequisites"
    deps = m.group(1).split()
    assert "pyproject.toml" in deps and "setup.py" in deps
    for dep in deps:
        assert dep.split("/")[0] in kept, f"{dep}: make setup needs it, the image excludes it"
        assert (REPO / dep).exists(), f"{dep} missing from the repository"


def test_dockerfile_installs_with_the_makefile_commands():
    instrs = dockerfile_instructions(DOCKER / "Dockerfile")
    runs = [a for i, a in instrs if i == "RUN"]
    assert any(re.search(r"\bmake setup\b", r) for r in runs), "image must run `make setup`"
    assert not any("pip install" in r for r in runs), "pip commands belong in the Makefile"
    setup = makefile_recipe(r"^\$\(VENV\)/\.installed:")
    dev = makefile_recipe(r"^\$\(STAMP\):")
    assert any(re.search(r"-m pip install -q -e \.$", ln) for ln in setup)
    # `make test` installs through the same pip command, with the dev extras on top.
    assert any(re.search(r"-m pip install -q -e '\.\[dev\]'$", ln) for ln in dev)
    assert re.search(r"^setup: \$\(VENV\)/\.installed$", (REPO / "Makefile").read_text(), re.M)
    assert re.search(r"^test: setup-dev$", (REPO / "Makefile").read_text(), re.M)


def test_dockerfile_runtime_shape():
    instrs = dockerfile_instructions(DOCKER / "Dockerfile")
    frm = [a for i, a in instrs if i == "FROM"]
    args = dict(a.split("=", 1) for i, a in instrs if i == "ARG" and "=" in a)
    base = frm[0].replace("${PYTHON_IMAGE}", args.get("PYTHON_IMAGE", ""))
    assert re.match(r"python:3\.1[1-9]-slim", base), base
    users = [a for i, a in instrs if i == "USER"]
    assert users and users[-1] not in ("root", "0")
    run_setup = next(n for n, (i, a) in enumerate(instrs) if i == "RUN" and "make setup" in a)
    user_at = next(n for n, (i, a) in enumerate(instrs) if i == "USER")
    assert user_at < run_setup, "install as the non-root user"
    health = next(a for i, a in instrs if i == "HEALTHCHECK")
    assert "http://127.0.0.1:8000/api/health" in health
    cmd = next(a for i, a in instrs if i == "CMD")
    assert cmd.startswith('["gcs", "serve"') and '"--port", "8000"' in cmd
    assert 'gcs = "gcs.cli.main:main"' in (REPO / "pyproject.toml").read_text()


def test_px4_entrypoint_is_valid_shell():
    script = DOCKER / "px4-entrypoint.sh"
    res = subprocess.run(["sh", "-n", str(script)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    text = script.read_text()
    assert "etc/init.d-posix/rcS" in text and "sihsim_hex" in text
def test_gcs_serve_accepts_the_compose_arguments():
    from gcs.cli.main import build_parser

    services = compose()["services"]
    for svc in services.values():
        if svc.get("command", [None])[0] == "gcs":
            args = build_parser().parse_args(svc["command"][1:])
            assert callable(getattr(args, "func", None)), svc["command"]


def test_simulator_module_accepts_the_compose_arguments():
    sim = compose()["services"]["sim"]["command"]
    assert sim[:3] == ["python", "-m", "sim_bridge"]
    assert (REPO / "sim_bridge" / "__main__.py").is_file()
    res = subprocess.run([sys.executable, "-m", "sim_bridge", "--help"], capture_output=True,
                         text=True, cwd=REPO, timeout=60)
    assert res.returncode == 0, res.stderr
    for flag in (a for a in sim[3:] if a.startswith("--")):
        assert flag in res.stdout, f"python -m sim_bridge has no {flag}"
