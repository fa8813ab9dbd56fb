"""Find a Python that has numpy, h5py and matplotlib (standard library only).

The interpreter that started a script may lack them (a pyenv or venv Python).
A script calls ensure_scientific_python() first: if the imports fail it
re-executes itself, with the same arguments, under the first of $SLUNG_PYTHON,
python3 on PATH and /usr/bin/python3 that has them, else exits with a message.
"""
import os
import shutil
import subprocess
import sys

_REQUIRED = ("numpy", "h5py", "matplotlib")
_GUARD = "SLUNG_ANALYSIS_REEXEC"  # stops a loop if the other one lacks them too


def _missing():
    missing = []
    for name in _REQUIRED:
        try:
            __import__(name)
        except ImportError:
            missing.append(name)
    return missing


def _has_packages(python):
    probe = [python, "-c", "import " + ", ".join(_REQUIRED)]
    return subprocess.run(probe, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL).returncode == 0


def ensure_scientific_python():
    missing = _missing()
    if not missing:
        return
    here = os.path.realpath(sys.executable or "")
    if not os.environ.get(_GUARD):
        for cand in (os.environ.get("SLUNG_PYTHON"), shutil.which("python3"), "/usr/bin/python3"):
            if cand and os.path.isfile(cand) and os.access(cand, os.X_OK) \
                    and os.path.realpath(cand) != here and _has_packages(cand):
                os.environ[_GUARD] = "1"
                script = os.path.abspath(sys.argv[0])
                os.execv(cand, [cand, script] + sys.argv[1:])
    sys.stderr.write(
        "slung analysis: this Python (%s) lacks %s, and so do $SLUNG_PYTHON, python3 "
        "and /usr/bin/python3.\nInstall them (Debian: apt-get install python3-numpy "
        "python3-h5py python3-matplotlib) or set SLUNG_PYTHON to an interpreter that has "
        "them.\n" % (sys.executable, ", ".join(missing)))
    sys.exit(1)
