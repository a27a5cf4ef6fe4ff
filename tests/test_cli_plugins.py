"""`--plugin PATH` of the CLI (issue 25): loaded before the options are read, so a plugin's
architecture, scenario and dotted parameters are accepted; a bad plugin file is a
one-line error naming it (exit 2), never a traceback."""

import subprocess
import sys

PLUGIN = "tests/plugins/pd_law.py"


def yanksim(*args):
    return subprocess.run([sys.executable, "-m", "app.cli", *args], capture_output=True, text=True)


def test_run_takes_a_plugin_architecture_scenario_and_parameter():
    p = yanksim("run", "--plugin", PLUGIN, "--architecture", "pd_law", "--scenario", "soft_contact",
                "--duration", "0.5", "--set", "pd_law.kp=2000")
    assert p.returncode == 0, p.stderr
    assert "soft_contact" in p.stdout and "first_contact_s" in p.stdout
    # without the plugin the same names are refused
    p = yanksim("run", "--architecture", "pd_law", "--duration", "0.1")
    assert p.returncode == 2 and "pd_law" in p.stderr


def test_a_plugin_parameter_outside_its_rule_is_refused_naming_it():
    p = yanksim("run", f"--plugin={PLUGIN}", "--set", "pd_law.kf=100", "--duration", "0.1")
    assert p.returncode == 2
    assert "pd_law.kf=100: must be finite, >= 0 and <= 10" in p.stderr and "Traceback" not in p.stderr


def test_params_lists_a_plugins_parameters_with_their_rules():
    p = yanksim("params", "--plugin", PLUGIN, "--grep", "pd_law")
    assert p.returncode == 0, p.stderr
    rows = {line.split()[0]: line for line in p.stdout.splitlines()}
    assert set(rows) == {"pd_law.kp", "pd_law.kd", "pd_law.kf"}
    assert "<= 10" in rows["pd_law.kf"] and "> 0" in rows["pd_law.kp"]


def test_a_bad_plugin_file_is_one_line_naming_it(tmp_path):
    raises = tmp_path / "raises.py"
    raises.write_text('raise RuntimeError("boom")\n')
    empty = tmp_path / "empty.py"
    empty.write_text("x = 1\n")
    wrong = tmp_path / "wrong.py"
    wrong.write_text("from core.plugins import register_controller\n"
                     "def law(own, held):\n    return 0.0\n"
                     "register_controller('two_args', law)\n")
    missing = tmp_path / "missing.py"
    for path, why in ((raises, "RuntimeError: boom"), (empty, "registers no plugin"),
                      (wrong, "takes 2 arguments"), (missing, "no such file")):
        for cmd in ("run", "serve", "transparency"):
            p = yanksim(cmd, "--plugin", str(path))
            assert p.returncode == 2, (cmd, path, p.stderr)
            err = p.stderr.strip()
            assert "Traceback" not in err and len(err.splitlines()) == 1, err
            assert str(path) in err and why in err, err


def test_transparency_takes_a_plugin_architecture(tmp_path):
    p = yanksim("transparency", "--plugin", PLUGIN, "--architecture", "pd_law", "--points", "20",
                "--out", str(tmp_path / "tr"))
    assert p.returncode in (0, 1), p.stderr
    assert "pd_law" in p.stdout + p.stderr and (tmp_path / "tr" / "transparency.json").exists()


def test_help_lists_the_plugin_option():
    for cmd in ("run", "serve", "sweep", "transparency"):
        p = yanksim(cmd, "--help")
        assert p.returncode == 0 and "--plugin PATH" in p.stdout, cmd


def test_serve_starts_on_a_plugin_architecture_only_once_its_plugin_is_loaded():
    # app.server.serve replaced: what `yanksim serve` would start the live run with
    script = ("import sys, app.server as s\n"
              "s.serve = lambda **k: print('architecture:', k['architecture']) or 0\n"
              "from app.cli.main import main\n"
              "sys.exit(main(sys.argv[1:]))\n")
    def cli(*args):
        return subprocess.run([sys.executable, "-c", script, *args], capture_output=True, text=True)

    p = cli("serve", "--plugin", PLUGIN, "--architecture", "pd_law")
    assert p.returncode == 0 and "architecture: pd_law" in p.stdout, p.stderr
    p = cli("--architecture", "pd_law")  # `yanksim` alone is serve
    assert p.returncode == 2 and "invalid choice: 'pd_law'" in p.stderr
