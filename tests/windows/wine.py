"""Running the Windows build (dist/motus-windows-x64, from `make windows`) under Wine, for the
tests in this folder: one Wine prefix in the cache, reused across runs (its first start takes a
few seconds), Wine's own messages off, no Gecko/Mono install prompts."""
import os
import pathlib
import shutil
import subprocess

ROOT = pathlib.Path(__file__).resolve().parents[2]
DIST = pathlib.Path(os.environ.get("MOTUS_WINDOWS_DIST", ROOT / "dist" / "motus-windows-x64"))
MOTUS_EXE = DIST / "motus.exe"
CACHE = pathlib.Path(os.environ.get("XDG_CACHE_HOME", pathlib.Path.home() / ".cache")) / "motus"


def wine_binary():
    for c in ("/usr/lib/wine/wine64", shutil.which("wine64") or "", shutil.which("wine") or ""):
        if c and os.access(c, os.X_OK):
            return c
    raise AssertionError("no wine64: scripts/windows/packages installs it (Debian wine64)")


def env(display=False, extra=None):
    """Wine's environment (Wine hands the variables to the program); without `display` no X
    server is offered (console programs need none)."""
    e = dict(os.environ)
    e.update(extra or {})
    e.update({
        "WINEPREFIX": str(CACHE / "wine-prefix"),
        "WINEDEBUG": "-all",
        "WINEDLLOVERRIDES": "mscoree,mshtml=",  # no .NET / browser install dialogs
        # DLLs beside the exe are found by Windows itself; this adds the folder for other exes.
        "WINEPATH": "Z:" + str(DIST).replace("/", "\\"),
    })
    if not display:
        e.pop("DISPLAY", None)
    return e


def command(exe, *args):
    """argv running `exe` under Wine; Unix paths in args work as they are (Wine maps / to Z:)."""
    return [wine_binary(), str(exe), *map(str, args)]


def run(exe, *args, timeout=900, display=False, cwd=ROOT, extra_env=None):
    cmd = command(exe, *args)
    if display:  # a virtual X server for WGL (Wine's opengl32 over Mesa's GLX)
        cmd = ["xvfb-run", "-a", "-s", "-screen 0 640x480x24"] + cmd
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env(display, extra_env), cwd=cwd)


def wrapper(tmp_path):
    """A shell script that runs motus.exe under Wine with its arguments, for tests written
    against a `motus` binary path (tests/python/test_vmc.py)."""
    w = tmp_path / "motus-wine"
    e = env()
    exports = "".join(f"export {k}='{e[k]}'\n" for k in ("WINEPREFIX", "WINEDEBUG", "WINEDLLOVERRIDES", "WINEPATH"))
    w.write_text(f"#!/bin/sh\n{exports}unset DISPLAY\nexec '{wine_binary()}' '{MOTUS_EXE}' \"$@\"\n")
    w.chmod(0o755)
    return w


def require_dist():
    assert MOTUS_EXE.exists(), f"{MOTUS_EXE} missing: `make windows` builds it (make test runs it first)"
