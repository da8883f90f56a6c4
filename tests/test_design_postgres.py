"""Design studies shared through a real PostgreSQL server.

A throw-away cluster (Debian's ``postgresql`` package, which ``scripts/test.sh`` installs) is
made in a temporary folder, listens on a free local port and is stopped at the end. The
multi-machine recipe of ``docs/design.md`` runs as written (its settings line replaced),
with two commands as two machines; a killed worker's trial is retried.
"""

from __future__ import annotations

import json
import os
import pwd
import re
import secrets
import shutil
import signal
import socket
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import pytest

optuna = pytest.importorskip("optuna")
pytest.importorskip("psycopg", reason="the PostgreSQL driver (psycopg) is not installed")

from cablekit.design.storage import open_storage  # noqa: E402
from cablekit.design.study import counted  # noqa: E402
from test_design_study import (  # noqa: E402
    _no_held_study_left,  # noqa: F401 - the fixture that kills a held study left behind
    held_pids,
    retried_from,
    start_held_study,
    wait_until,
)

DOCS = Path(__file__).resolve().parents[1] / "docs" / "design.md"
STEP = 0.2


def _pg_program(name: str) -> str | None:
    """A PostgreSQL server program: on the PATH, or in Debian's versioned folder."""
    found = shutil.which(name)
    if found:
        return found
    paths = [p for p in Path("/usr/lib/postgresql").glob(f"*/bin/{name}") if p.is_file()]
    paths.sort(key=lambda p: int(p.parts[-3]) if p.parts[-3].isdigit() else 0)
    return str(paths[-1]) if paths else None


@dataclass(frozen=True)
class Server:
    host: str
    port: int
    socket_dir: str
    as_owner: tuple  # the command prefix that runs a program as the cluster's owner

    def run_as_owner(self, script: str, env: dict) -> subprocess.CompletedProcess:
        """A shell script as the cluster's superuser, through its Unix socket."""
        env = {"PGHOST": self.socket_dir, "PGPORT": str(self.port), "PGUSER": "postgres", **env}
        cmd = [*self.as_owner, "env", *[f"{k}={v}" for k, v in env.items()], "bash", "-c"]
        return subprocess.run([*cmd, script], capture_output=True, text=True, timeout=900)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def postgres():
    """A PostgreSQL cluster of its own: made, started, and stopped and removed after."""
    initdb, pg_ctl = _pg_program("initdb"), _pg_program("pg_ctl")
    if initdb is None or pg_ctl is None:
        pytest.skip(
            "no PostgreSQL server (initdb, pg_ctl) on this machine: on Debian, "
            "scripts/test.sh installs it (apt-get install postgresql)"
        )
    root = Path(tempfile.mkdtemp(prefix="cablekit-pg-"))
    as_owner: tuple = ()
    if os.geteuid() == 0:
        # initdb refuses to run as root: the cluster belongs to the postgres system user.
        try:
            owner = pwd.getpwnam("postgres")
        except KeyError:
            pytest.skip("running as root and there is no postgres system user to own a cluster")
        os.chown(root, owner.pw_uid, owner.pw_gid)
        as_owner = (shutil.which("runuser") or "runuser", "-u", "postgres", "--")
    data, log = root / "data", root / "server.log"
    port = _free_port()
    subprocess.run(
        [*as_owner, initdb, "-D", str(data), "-U", "postgres", "-E", "UTF8",
         "--auth-local=trust", "--auth-host=scram-sha-256"],
        check=True, capture_output=True, timeout=900,
    )  # fmt: skip
    options = f"-p {port} -k {root} -c listen_addresses=127.0.0.1"
    started = subprocess.run(
        [*as_owner, pg_ctl, "-D", str(data), "-l", str(log), "-w", "-t", "600", "-o", options,
         "start"],
        capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    if started.returncode != 0:
        shutil.rmtree(root, ignore_errors=True)
        pytest.fail(f"PostgreSQL did not start: {started.stdout}{started.stderr}")
    try:
        yield Server("127.0.0.1", port, str(root), as_owner)
    finally:
        subprocess.run(
            [*as_owner, pg_ctl, "-D", str(data), "-m", "immediate", "-w", "stop"],
            capture_output=True, timeout=900,
        )  # fmt: skip
        shutil.rmtree(root, ignore_errors=True)


def recipe_blocks() -> tuple[str, str, str]:
    """The settings, server and worker blocks of the multi-machine recipe in docs/design.md."""
    text = DOCS.read_text(encoding="utf-8")
    section = text.split("**Several machines**", 1)[1]
    blocks = re.findall(r"```bash\n(.*?)```", section, flags=re.S)[:3]
    assert len(blocks) == 3, "docs/design.md: the recipe has a settings, server, worker block"
    return tuple(blocks)


@pytest.fixture(scope="module")
def database(postgres):
    """The recipe's database, made by its server block as written; the settings it used."""
    settings, server_block, _ = recipe_blocks()
    names = re.findall(r"\b([A-Z_]+)=", settings)
    assert names == ["DB_HOST", "DB_PASSWORD", "TRIALS", "WORKERS"], settings
    env = {"DB_HOST": f"{postgres.host}:{postgres.port}", "DB_PASSWORD": secrets.token_hex(8)}
    done = postgres.run_as_owner(server_block, env)
    assert done.returncode == 0, done.stdout + done.stderr
    return env


def test_the_docs_recipe_shares_one_study_between_two_machines(database, tmp_path):
    # Two commands of the recipe at once, each a "machine" with its own folder: one study,
    # every trial once, none lost.
    _, _, worker_block = recipe_blocks()
    n = 24
    env = {**os.environ, **database, "TRIALS": str(n), "WORKERS": "1"}
    procs = []
    for machine in ("m1", "m2"):
        cwd = tmp_path / machine
        cwd.mkdir()
        procs.append(
            subprocess.Popen(
                ["bash", "-c", "set -e\n" + worker_block],
                cwd=cwd,
                env=env,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
            )
        )
    for proc in procs:
        out, err = proc.communicate(timeout=3600)
        assert proc.returncode == 0, out + err
        assert "Traceback" not in err
    url = f"postgresql+psycopg://cablekit:{database['DB_PASSWORD']}@{database['DB_HOST']}/cablekit"
    study = optuna.load_study(study_name="b-volume", storage=open_storage(url))
    trials = study.get_trials()
    assert [t.number for t in trials] == list(range(len(trials)))
    assert all(t.state.name == "COMPLETE" and "result" in t.user_attrs for t in trials)
    assert n <= sum(counted(t) for t in trials) <= n + 1
    designs = [tuple(sorted(t.params.items())) for t in trials]
    assert len(designs) == len(set(designs))  # no design evaluated twice
    assert len({t.user_attrs["worker"] for t in trials}) == 2
    assert sum(t.user_attrs.get("base", False) for t in trials) == 1
    # Each machine's folder describes the shared study (password hidden in what it prints).
    for machine in ("m1", "m2"):
        (folder,) = (tmp_path / machine).glob("study-b-*")
        manifest = json.loads((folder / "design.json").read_text())
        assert manifest["storage"] == url and manifest["study"] == "b-volume"
        assert not (folder / "study.journal").exists()


def test_a_killed_worker_of_a_shared_study_is_retried(database, tmp_path):
    # Two workers on the server's study; one is killed inside an evaluation while the other
    # goes on: its trial is failed and run again with its parameters, nothing twice.
    url = f"postgresql+psycopg://cablekit:{database['DB_PASSWORD']}@{database['DB_HOST']}/cablekit"
    n = 24
    kwargs = dict(base="cdsmg-b", out=str(tmp_path / "out"), trials=n, workers=2, step=STEP)
    kwargs.update(storage=url, study="b-killed")
    proc, hold = start_held_study(tmp_path, **kwargs)
    wait_until(lambda: (hold / "held").exists(), proc, "a worker's 3rd trial")
    (victim,) = held_pids(hold)
    os.kill(victim, signal.SIGKILL)
    _, err = proc.communicate(timeout=3600)
    assert proc.returncode == 0, err
    assert "stopped abruptly (exit code -9)" in err
    trials = optuna.load_study(study_name="b-killed", storage=open_storage(url)).get_trials()
    (dead,) = [t for t in trials if t.state.name == "FAIL"]
    assert "failure" not in dead.user_attrs
    assert int(dead.user_attrs["worker"].split(":")[1]) == victim
    (again,) = retried_from(trials, dead.number)
    assert again.state.name == "COMPLETE" and again.params == dead.params
    finished = [t for t in trials if t.number != dead.number]
    assert all(t.state.name == "COMPLETE" for t in finished)
    designs = [tuple(sorted(t.params.items())) for t in finished]
    assert len(designs) == len(set(designs))
    assert n <= sum(counted(t) for t in trials) <= n + 1


def test_a_database_that_is_not_there_is_one_line_without_the_password(database, capsys, tmp_path):
    from cablekit.cli import main

    url = f"postgresql+psycopg://cablekit:{database['DB_PASSWORD']}@{database['DB_HOST']}/none"
    argv = ["design", "optimize", "cdsmg-b", "--storage", url, "--out", str(tmp_path / "o")]
    code = main(argv)
    _, err = capsys.readouterr()
    assert code == 1 and "storage: cannot open postgresql+psycopg://cablekit:***@" in err
    assert database["DB_PASSWORD"] not in err and "Traceback" not in err
