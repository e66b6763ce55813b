"""``ocra-icub-client-generator``: names, no overwrite, and the generated client runs."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from ocra_icub.client_generator import class_name, generate, main, validate_name
from tests.coms.helpers import env, server_process


@pytest.mark.parametrize("name, cls", [("hello-world", "HelloWorldClient"),
                                       ("Reach2", "Reach2Client"),
                                       ("my-client", "MyClient")])
def test_names(name, cls):
    assert class_name(validate_name(name)) == cls


@pytest.mark.parametrize("bad", ["", "2fast", "a_b", "a--b", "-a", "a-", "a b", "a/b",
                                 "x" * 65, "héllo"])
def test_bad_names_are_refused(bad, capsys):
    with pytest.raises(ValueError, match="letters, digits"):
        validate_name(bad)
    assert main(["--dir", "/nonexistent", "--", bad]) == 2


def test_refuses_to_overwrite_without_force(tmp_path, capsys):
    assert main(["hello-world", "--dir", str(tmp_path)]) == 0
    client = tmp_path / "hello-world" / "src" / "hello_world" / "client.py"
    client.write_text("# mine\n")
    assert main(["hello-world", "--dir", str(tmp_path)]) == 2
    assert "--force" in capsys.readouterr().err
    assert client.read_text() == "# mine\n"
    assert main(["hello-world", "--dir", str(tmp_path), "--force"]) == 0
    assert "class HelloWorldClient" in client.read_text()
    for f in ("pyproject.toml", "README.md", "src/hello_world/main.py"):
        assert (tmp_path / "hello-world" / f).is_file()


@pytest.mark.slow
def test_generated_client_runs_against_the_server(tmp_path):
    root = generate("hello-world", tmp_path)
    e = env()
    e["PYTHONPATH"] = str(root / "src") + os.pathsep + e["PYTHONPATH"]
    with server_process("--no-realtime") as (proc, ep):
        res = subprocess.run([sys.executable, "-m", "hello_world.main", "--connect", ep,
                              "--duration", "20", "--timeout", "60"], env=e,
                             capture_output=True, text=True, timeout=120)
        assert res.returncode == 0, res.stdout + res.stderr
        assert "tasks on the server" in res.stdout and "r_hand" in res.stdout
    assert proc.returncode == 0
