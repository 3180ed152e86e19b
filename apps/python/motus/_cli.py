"""The wheel's ``motus`` command: runs the C++ CLI shipped inside the package (motus/bin/motus)."""
from __future__ import annotations

import os
import sys
from pathlib import Path


def main() -> None:
    exe = Path(__file__).resolve().parent / "bin" / "motus"
    if not exe.is_file():
        sys.exit(f"motus: the CLI is not in this installation ({exe} missing); reinstall the package")
    os.execv(str(exe), [str(exe), *sys.argv[1:]])


if __name__ == "__main__":
    main()
