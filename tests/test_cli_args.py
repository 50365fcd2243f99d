"""The command-line tools without a subprocess (fast tier): options, validation before any work,
the recorded experiments, the defaults a kind prints."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import pytest
import yaml
from conftest import ROOT, script

EXPERIMENTS = sorted((ROOT / "experiments" / "agents").glob("*.yaml"))


class _ParsedError(Exception):
    def __init__(self, parser) -> None:
        super().__init__("parsed")
        self.parser = parser


def test_every_cli_documents_every_option_and_shares_the_vocabulary(monkeypatch):
    """Each script's parser (built by quad_env.bench.cli.parser): every option has a help text, and the
    shared flags mean one thing (--eval-seeds and --jobs are numbers, --out a directory default)."""
    from quad_env.bench.cli import SHARED

    seen: dict[str, argparse.ArgumentParser] = {}

    def capture(self, args=None, namespace=None):
        raise _ParsedError(self)

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", capture)
    names = sorted(p.stem for p in (ROOT / "scripts").glob("*.py") if p.stem not in ("__init__", "cli"))  # cli: below
    for name in names:
        mod = script(name)
        try:
            mod.main([])
        except _ParsedError as parsed:
            seen[name] = parsed.parser
    assert set(seen) == set(names)
    for name, p in seen.items():
        assert p.formatter_class.__name__ == "HelpFormatter", name
        for action in p._actions:
            if action.option_strings and action.dest != "help":
                assert action.help, (name, action.option_strings)
            if action.help and action.default not in (None, False, argparse.SUPPRESS) and action.option_strings:
                assert "(default" not in action.help, (name, action.option_strings)  # the formatter adds it once
            if "--eval-seeds" in action.option_strings or "--jobs" in action.option_strings:
                assert action.type is int, (name, action.option_strings)
            for flag in set(action.option_strings) & set(SHARED):  # one default per shared flag
                if name not in ("benchmark", "train"):  # their flags override a preset or a config: None
                    assert action.default == SHARED[flag]["default"], (name, flag, action.default)
            assert not {"--episodes", "--workers", "--agent", "--from"} & set(action.option_strings), name


@pytest.mark.parametrize("path", EXPERIMENTS, ids=[p.stem for p in EXPERIMENTS])
def test_every_recorded_experiment_loads_and_validates(path):
    """Each file under experiments/agents is a config ``train --config`` runs: it loads, resolves
    and passes every check a run makes before it starts."""
    from agents.checks import check
    from agents.config import TrainConfig
    from agents.registry import AGENTS

    config = TrainConfig.from_file(path)
    check(config)
    assert config.kind in AGENTS


def test_a_recorded_experiment_is_its_kind_and_what_it_changes_plus_its_result():
    """Each recorded file names its kind and only the settings it changes from the kind's resolved
    setting (so a new setting of the kinds touches none of them), and carries its result row;
    ``quad-env experiments --table`` is built from those rows, one per file."""
    from agents.config import SECTIONS
    from agents.records import RESULT_COLUMNS, experiment_result, experiment_table
    from agents.registry import agent_kind

    def leaves(d: dict, prefix: str = ""):
        for k, v in d.items():
            yield from leaves(v, f"{prefix}{k}.") if isinstance(v, dict) and v else [(f"{prefix}{k}", v)]

    for path in EXPERIMENTS:
        fields = yaml.safe_load(path.read_text())
        assert set(fields) <= {"kind", *SECTIONS, "result"}, path.name
        kind = dict(leaves(agent_kind(fields["kind"]).mapping((fields.get("env") or {}).get("id"))))
        changed = {k: v for k, v in leaves(fields) if not k.startswith(("kind", "result.", "run."))}
        same = [k for k, v in changed.items() if kind.get(k, object()) == v]
        assert not same, (path.name, same)  # nothing restated that the kind already says
        assert set(experiment_result(path)) == set(RESULT_COLUMNS)
    table = experiment_table(EXPERIMENTS).splitlines()
    assert len(table) == 2 + len(EXPERIMENTS)
    assert all(f"| `{p.stem}` |" in "\n".join(table) for p in EXPERIMENTS)


def test_the_archive_is_outside_the_packages():
    """The recorded experiments live in experiments/, not in a package: agents/ ships no YAML but
    its kind files and the zoo's SAC starting point."""
    assert len(EXPERIMENTS) >= 50
    shipped = [p.relative_to(ROOT / "agents") for p in (ROOT / "agents").rglob("*.y*ml")]
    assert shipped and all(p.parts[0] in ("kinds", "hyperparams") for p in shipped), shipped


def test_another_programs_zip_is_refused_before_any_job(tmp_path, capsys):
    """An rl-zoo3 / plain SB3 zip (no quad_env agent I/O, no run folder) is a usage error naming it."""
    import zipfile

    from quad_env_scripts.cli import COMMANDS

    zoo = tmp_path / "ppo-quad.zip"
    with zipfile.ZipFile(zoo, "w") as z:
        z.writestr("data", "{}")
    for command in ("evaluate", "benchmark", "envelope", "record"):
        with pytest.raises(SystemExit) as e:
            script(COMMANDS[command][0]).main(["--agents", str(zoo), "--out", str(tmp_path / "out")])
        assert e.value.code == 2
        err = capsys.readouterr().err
        assert f"{zoo} is not a quad_env agent" in err and "no agent kind" in err, err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("kind", ["residual", "residual_general", "direct", "direct_randomized", "direct_bootstrapped"])
def test_print_config_is_the_kind_resolved_and_reruns_as_a_config(kind, capsys, tmp_path):
    """``train --kind K --print-config`` prints the kind's configuration in its sections; that file,
    given to ``train --config``, is the same configuration; a direct kind has no residual section."""
    from agents.config import TrainConfig

    train = script("train")
    train.main(["--kind", kind, "--print-config"])
    printed = yaml.safe_load(capsys.readouterr().out)
    assert printed == TrainConfig.of(kind).to_dict()
    assert list(printed) == ["kind", "env", "actor", *(["residual"] if kind.startswith("residual") else []),
                             *(["imitation"] if kind == "direct_bootstrapped" else []), "ppo", "run"]  # fmt: skip
    path = tmp_path / "mine.yaml"
    path.write_text(yaml.safe_dump(printed))
    train.main(["--config", str(path), "--print-config"])
    assert yaml.safe_load(capsys.readouterr().out) == printed


def test_timesteps_are_whole_rollouts():
    from agents.config import TrainConfig

    assert TrainConfig.of("direct", {"ppo.n_timesteps": 8192}).total_timesteps == 16_384  # 32 x 512
    assert TrainConfig.of("residual", {"ppo.n_timesteps": 8192}).total_timesteps == 8192  # 32 x 256
    assert TrainConfig.of("residual").total_timesteps == 2_007_040  # what PPO always trained


#: (command, arguments) that must fail before any work: argparse's exit 2, no folder left behind.
BAD = [
    ("train", ["--set", "ppo.gama=0.9"]),
    ("train", ["--set", "ppo.n_env=4"]),
    ("train", ["--set", "n_envs=4"]),
    ("train", ["--train-scenario", "windy"]),
    ("train", ["--set", "env.kwargs.foo=1"]),
    ("train", ["--kind", "residual_guarded"]),
    ("train", ["--set", "kind=residual"]),  # the kind is no section key
    ("train", ["--env-id", "quad_env/Nope-v0"]),
    ("evaluate", ["--controllers", "lqr"]),
    ("evaluate", ["--agents", "runs/nope/final_model.zip"]),
    ("evaluate", ["--scenarios", "windy"]),
    ("benchmark", ["--scenarios", "windy"]),
    ("benchmark", ["--train-scenario", "windy"]),
    ("benchmark", ["--agents", "runs/nope/final_model.zip"]),
    ("benchmark", ["--vehicle", "moon"]),
    ("benchmark", ["--vehicle", "crazyflie", "--scenarios", "payload_0.6"]),  # more than its rotors lift
    ("tune", ["--vehicle", "moon"]),
    ("export-c", ["--design", "kalman_adaptive"]),  # the bank is not written in C
    ("export-c", ["--design", "lqr"]),
    ("envelope", ["--vehicle", "moon"]),
    ("envelope", ["--compare", "results/nope", "results/nada"]),
    ("record", ["--controllers", "lqr"]),
    ("record", ["--scenarios", "payload+windy"]),
    ("envelope", ["--agents", "runs/nope/final_model.zip"]),
    ("envelope", ["--controllers", "lqr"]),
    ("experiments", ["experiments/agents/nope.yaml"]),
    ("tune", ["--controllers", "lqr"]),
    ("train", ["--set", "ppo.gamma=abc"]),
    ("train", ["--set", "ppo.n_steps=0"]),
    ("train", ["--set", "ppo.n_envs=abc"]),
    ("train", ["--config", "nofile.yaml"]),
    ("train", ["--resume", "runs/nope/final_model.zip"]),
    ("evaluate", ["--eval-seeds", "0"]),
    ("benchmark", ["--seeds", "0"]),
    ("envelope", ["--eval-seeds", "0"]),
    ("generalization", ["--results", "results/nope"]),
    ("generalization", ["--results", "results/missing", "--cells", "moon:nominal"]),
    ("generalization", ["--results", "results/missing", "--cells", "circle:windy"]),
    ("evaluate", ["--scenarios", "wind_dryden_85"]),  # a typo for 8.5: past what the vehicle can fly
    ("benchmark", ["--scenarios", "hard+wind_constant_1000"]),
    ("benchmark", ["--table", "results/nope"]),
    ("benchmark", ["--replot", "results/nope"]),
    ("record", ["--seconds", "-1"]),
    ("evaluate", ["--agents", "pyproject.toml"]),  # a file, not an agent's zip
    ("evaluate", ["--agents"]),  # the flag without a path: not the default baselines silently
    ("evaluate", ["--warmup", "10"]),  # the whole episode: no RMSE window left
    ("evaluate", ["--warmup", "-1"]),
    ("evaluate", ["--scenarios", "payload_-0.5"]),
    ("train", ["--kind", "direct", "--set", "actor.history=4"]),  # a history needs the observer
    ("train", ["--set", "actor.observer_taus=[-1]"]),
    ("train", ["--set", "ppo.policy_kwargs.activation_fn=relu"]),  # a key no actor reads
    ("train", ["--kind", "nope.yml"]),
    ("experiments", ["experiments/agents/direct-odd.yaml", "--scenarios", "windy"]),
]


@pytest.mark.parametrize(("command", "args"), BAD, ids=[f"{c} {' '.join(a)}" for c, a in BAD])
def test_a_bad_argument_fails_before_any_work(command, args, tmp_path, capsys, monkeypatch):
    from quad_env_scripts.cli import COMMANDS

    monkeypatch.chdir(ROOT)
    out = tmp_path / "out"
    where = {
        "train": ["--runs-dir", str(out)],
        "benchmark": ["--out", str(out), "--runs-dir", str(out)],
        "experiments": ["--runs-dir", str(out)],
        "tune": ["--out", str(out), "--tuned-dir", str(out)],
    }
    mod = script(COMMANDS[command][0])
    with pytest.raises(SystemExit) as e:
        mod.main([*args, *where.get(command, ["--out", str(out)])])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "error:" in err and not out.exists()
    for word in (
        "gama",
        "windy",
        "lqr",
        "nope",
        "n_env",
        "foo",
        "residual_guarded",
        "moon",
        "abc",
        "nofile",
        "wind_dryden_85",
        "60.3 m/s",
        "seconds",
        "pyproject.toml",
        "history",
        "observer_taus",
        "activation_fn",
    ):
        if any(word in a for a in args):
            assert word in err  # the message names what was wrong


def test_agent_labels_are_distinct_and_name_the_run():
    from quad_env.bench.cli import agent_labels

    paths = ["runs/a/final_model.zip", "runs/b/final_model.zip", "runs/a/checkpoints/rl_model_8_steps.zip",
             "x/mine.zip", "y/mine.zip", "runs/a/final_model.zip"]  # fmt: skip
    assert agent_labels(paths) == ["a", "b", "a-2", "mine", "mine-2", "a-3"]


#: A direct agent's config.yaml as the version before the sections wrote it (flat, every field).
FLAT_DIRECT = {
    "actor": "odd_isotropic", "actor_init": "zero", "actor_net": [], "base": "linear_error", "checkpoint_freq": 100000,
    "env_id": "quad_env/Track-v2", "env_kwargs": {}, "env_threads": 2, "estimate_differences": False,
    "eval_episodes": 3, "eval_freq": 50000, "eval_scenarios": ["nominal", "hard"], "guard": False, "history": 0,
    "integral": False, "kind": "direct", "log_std_init": -1.5, "n_envs": 512, "observer_taus": [],
    "ppo": {"batch_size": 2048, "clip_range": 0.2, "ent_coef": 0.01, "gae_lambda": 0.95, "gamma": 0.99,
            "learning_rate": 0.001, "max_grad_norm": 0.5, "n_epochs": 5, "n_steps": 32,
            "policy_kwargs": {"net_arch": {"vf": [128, 128]}}},
    "privileged_critic": False, "progress_bar": True, "reference": "figure8", "residual_penalty": 0.1,
    "residual_scale": [576.0, 576.0, 8.0], "runs_dir": "runs", "scenario": "nominal", "seed": 0, "tilt_margin": 0.8,
    "tilt_penalty": 0.0, "total_timesteps": 3014656, "vec_env": "quad",
}  # fmt: skip


def test_an_older_runs_config_upgrades_to_its_kind(tmp_path):
    """Old run folders still load: a flat config.yaml (the residual keys a direct agent carried and
    that did nothing dropped), and one written before kinds had one name (``agent`` and ``mode``)
    with the policy's log std and actor widths inside ``ppo``, load as today's direct kind."""
    from agents.config import TrainConfig
    from agents.legacy import upgrade
    from agents.runs import config_from_run

    today = TrainConfig.of("direct")
    (tmp_path / "config.yaml").write_text(yaml.safe_dump(FLAT_DIRECT))
    assert config_from_run(tmp_path) == today
    old = {k: v for k, v in FLAT_DIRECT.items() if k not in ("kind", "log_std_init", "actor_net")}
    old.update(agent="direct", mode="direct", normalize_reward=True)
    old["ppo"] = {**old["ppo"], "policy_kwargs": {"log_std_init": -1.5, "net_arch": {"pi": [], "vf": [128, 128]}}}
    assert TrainConfig.from_dict(upgrade(old)) == today
    older = {k: v for k, v in old.items() if k not in ("agent", "guard", "base")}  # before kinds and guards
    assert TrainConfig.from_dict(upgrade(older)).kind == "direct"


def documented_commands() -> list[tuple[str, list[str]]]:
    """Every ``quad-env ...`` command the README, docs/ and the commands' ``--help`` examples show:
    (where, arguments after ``quad-env``), placeholders left in (``runs/<run>``, ``FILE``, ...)."""
    import shlex

    found: list[tuple[str, str]] = []
    for path in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        text = path.read_text()
        for block in re.findall(r"```bash\n(.*?)```", text, flags=re.S):
            found += [(path.name, line) for line in block.replace("\\\n", " ").splitlines()]
        found += [(path.name, m) for m in re.findall(r"`(quad-env [^`]+)`", text.replace("\n", " "))]
    for path in sorted((ROOT / "scripts").glob("*.py")):
        doc = path.read_text().split('"""')[1].replace("\\\\\n", " ")  # a continued line, as written in source
        found += [(path.name, line) for line in doc.replace("\\\n", " ").splitlines()]
    out = []
    for where, line in found:
        line = line.split("  #")[0].split(" # ")[0].strip()
        if line.startswith("quad-env"):
            out.append((where, shlex.split(line)[1:]))
    return out


#: Names in documented paths that stand for the reader's own (``runs/<run>/...``, ``FILE``).
PLACEHOLDER = re.compile(r"<[a-z]+>|^(FILE|DIR|NAME|ZIP)(\.yaml)?$")


def test_every_documented_command_parses_and_names_what_exists(monkeypatch):
    """Each documented command is valid for its command's parser (no flag that does not exist, no
    bad choice or type), and every scenario, controller, kind and file it names exists (paths with
    placeholders aside); the README's commands also run, tiny, in tests/test_cli.py."""
    from baselines import CONTROLLERS
    from quad_env.bench.presets import expand_scenarios
    from quad_env.scenarios import make_scenario
    from quad_env_scripts.cli import COMMANDS

    commands = documented_commands()
    assert len(commands) >= 60

    def capture(self, args=None, namespace=None):
        ns, rest = original(self, args, namespace)
        if rest:
            self.error(f"unrecognized arguments: {' '.join(rest)}")
        raise _ParsedError(ns)

    original = argparse.ArgumentParser.parse_known_args
    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", capture)
    for where, args in commands:
        if not args or args[0].startswith("-"):
            continue  # quad-env --help
        assert args[0] in COMMANDS, (where, args)
        if "--help" in args:
            continue
        mod = script(COMMANDS[args[0]][0])
        try:
            mod.main(args[1:])
        except _ParsedError as done:
            ns = vars(done.parser)
        except SystemExit as e:
            raise AssertionError(f"{where}: quad-env {' '.join(args)} does not parse") from e
        else:
            raise AssertionError(f"{where}: quad-env {' '.join(args)} ran instead of stopping at its parser")
        for sc in ns.get("scenarios") or []:
            for name in expand_scenarios([sc]):
                make_scenario(name)
        if args[0] != "tune":
            for c in ns.get("controllers") or []:
                assert c in CONTROLLERS, (where, args, c)
        for key in ("config", "agents", "resume"):
            value = ns.get(key)
            for p in [value] if isinstance(value, str) else value or []:
                if not PLACEHOLDER.search(Path(p).name) and "<" not in p:
                    assert (ROOT / p).exists(), (where, args, p)


def test_the_readme_lists_every_scenario_and_the_vz_filter():
    """The README's scenario bullet names every scenario of quad_env.scenarios.SCENARIOS (with its
    brace and bracket shorthands expanded), and says that z'' follows v_z through the 20 rad/s filter."""
    import itertools

    from quad_env.scenarios import SCENARIOS

    text = (ROOT / "README.md").read_text()
    bullet = text[text.index("* **scenarios**") :].split("\n* ")[0]
    names = set()
    for token in re.findall(r"`([a-z0-9_.{},\[\]]+)`", bullet):
        token = re.sub(r"\[(_\w+)\]", r"{,\1}", token)
        parts = re.split(r"(\{[^}]*\})", token)
        options = [p[1:-1].split(",") if p.startswith("{") else [p] for p in parts]
        names |= {"".join(c) for c in itertools.product(*options)}
    assert set(SCENARIOS) <= names, sorted(set(SCENARIOS) - names)
    assert "20 rad/s filter" in text.replace("\n", " ")
