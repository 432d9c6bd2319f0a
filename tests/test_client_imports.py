"""The client side stays importable without casadi (a C++/Rust-free haptic PC needs no solver)."""

from __future__ import annotations

import subprocess
import sys

CLIENT_MODULES = ("connection", "devices", "errors", "force", "haptic", "haptic_cli", "loadtest", "loadtest_cli",
                  "solution", "timing")


def test_every_client_module_imports_without_loading_casadi_or_the_solver():
    code = ("import sys\n"
            + "".join(f"import pdqik.client.{m}\n" for m in CLIENT_MODULES)
            + "bad = [m for m in ('casadi', 'pdqik.server.solver', 'pdqik.server.codegen') if m in sys.modules]\n"
            + "print(','.join(bad))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == ""
