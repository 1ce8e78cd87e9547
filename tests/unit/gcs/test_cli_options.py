"""``python -m gcs``'s global options (--url, --sysid, --timeout, --json) on either side of the (sub)command."""

import pytest

from autopilot.common.exitcodes import ExitCode
from gcs.cli import DEFAULT_URL, build_parser
from tests.support.procs import gcs

# every command, nested ones down to their leaf, with its required positionals
COMMANDS = [
    ["heartbeat"],
    ["mission", "upload", "paper"],
    ["mission", "download"],
    ["mission", "download", "out.plan", "--format", "plan"],
    ["mission", "clear"],
    ["mission", "show", "paper"],
    ["param", "list"],
    ["param", "get", "MPC_THR_HOVER"],
    ["param", "set", "MPC_THR_HOVER", "0.5"],
    ["param", "save", "p.txt"],
    ["param", "load", "p.txt"],
    ["arm"],
    ["disarm", "--force"],
    ["takeoff", "5"],
    ["land"],
    ["rtl"],
    ["mode", "mission"],
    ["fly", "paper", "--sitl"],
    ["monitor"],
    ["attitude", "--roll", "2"],
    ["record", "f.tlog"],
    ["plot", "f.tlog"],
]
GLOBALS = ["--url", "udpout:10.0.0.1:14555", "--sysid", "7", "--timeout", "2.5", "--json"]
GIVEN = {"url": "udpout:10.0.0.1:14555", "sysid": 7, "timeout": 2.5, "json": True}
DEFAULTS = {"url": DEFAULT_URL, "sysid": None, "timeout": 10.0, "json": False}
BAD_URL = "udpin:127.0.0.1:notaport"  # pymavlink refuses it at once: no network, no waiting


def parse(*argv: str):
    return build_parser().parse_args(list(argv))


def globals_of(ns) -> dict:
    return {k: getattr(ns, k) for k in DEFAULTS}


def _id(cmd):
    return " ".join(cmd)


@pytest.mark.parametrize("cmd", COMMANDS, ids=_id)
def test_defaults_when_absent(cmd):
    assert globals_of(parse(*cmd)) == DEFAULTS


@pytest.mark.parametrize("cmd", COMMANDS, ids=_id)
def test_before_the_command(cmd):
    assert globals_of(parse(*GLOBALS, *cmd)) == GIVEN


@pytest.mark.parametrize("cmd", COMMANDS, ids=_id)
def test_after_the_command(cmd):
    ns = parse(*cmd, *GLOBALS)
    assert globals_of(ns) == GIVEN
    assert vars(ns) == {**vars(parse(*cmd)), **GIVEN}  # the command's own arguments are untouched


def test_after_an_intermediate_command():
    ns = parse("mission", "--url", "tcp:h:1", "--json", "upload", "paper")
    assert (ns.command, ns.action, ns.file, ns.url, ns.json) == ("mission", "upload", "paper", "tcp:h:1", True)


def test_before_is_not_reset_by_the_subcommand_default():
    ns = parse("--url", "tcp:h:1", "--timeout", "3", "--sysid", "2", "--json", "param", "get", "X")
    assert globals_of(ns) == {"url": "tcp:h:1", "sysid": 2, "timeout": 3.0, "json": True}


@pytest.mark.parametrize(
    "option, first, later, value",
    [
        ("--url", "tcp:a:1", "tcp:b:2", "tcp:b:2"),
        ("--sysid", "1", "9", 9),
        ("--timeout", "1", "4.5", 4.5),
    ],
)
def test_both_sides_the_later_one_wins(option, first, later, value):
    dest = option.removeprefix("--")
    assert getattr(parse(option, first, "heartbeat", option, later), dest) == value
    assert getattr(parse(option, first, "mission", "upload", "paper", option, later), dest) == value
    assert getattr(parse(option, first, "mission", option, first, "upload", "paper", option, later), dest) == value
    assert getattr(parse(option, first, "mission", option, later, "upload", "paper"), dest) == value


def test_mixed_sides():
    ns = parse("--url", "tcp:a:1", "--timeout", "3", "mission", "--sysid", "4", "upload", "paper", "--json")
    assert globals_of(ns) == {"url": "tcp:a:1", "sysid": 4, "timeout": 3.0, "json": True}


@pytest.mark.parametrize(
    "argv",
    [
        ["heartbeat", "--timeout", "soon"],
        ["param", "get", "X", "--sysid", "one"],
        ["heartbeat", "--url"],
        ["heartbeat", "--bogus"],
    ],
)
def test_bad_values_after_the_command_are_usage_errors(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        parse(*argv)
    assert exc.value.code == ExitCode.USAGE
    assert "usage:" in capsys.readouterr().err


@pytest.mark.parametrize(
    "cmd",
    [[], ["heartbeat"], ["mission"], ["mission", "upload"], ["param", "get"], ["fly"]],
    ids=lambda c: " ".join(c) or "top",
)
def test_help_lists_them(cmd, capsys):
    with pytest.raises(SystemExit) as exc:
        parse(*cmd, "--help")
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert all(opt in out for opt in ("--url URL", "--sysid SYSID", "--timeout TIMEOUT", "--json"))


def test_end_to_end_url_after_the_command_is_used():
    r = gcs("--url", DEFAULT_URL, "heartbeat", "--url", BAD_URL, "--timeout", "5", timeout=60)
    out = " ".join(r.stdout.split())  # rich wraps at the terminal width
    assert r.returncode == ExitCode.NO_VEHICLE, r.stdout + r.stderr  # the CLI's own error, not argparse's exit 2
    assert f"cannot open {BAD_URL}" in out and "usage:" not in r.stderr


def test_end_to_end_nested_json_after_the_command():
    r = gcs("param", "get", "MPC_THR_HOVER", "--json", "--url", BAD_URL, timeout=60)
    assert r.returncode == ExitCode.NO_VEHICLE, r.stdout + r.stderr
    assert r.stdout == ""  # --json: messages go to stderr, stdout stays for JSON
    assert f"cannot open {BAD_URL}" in " ".join(r.stderr.split())
