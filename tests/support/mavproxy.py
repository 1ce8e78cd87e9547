"""The real MAVProxy (1.8.75) driven on stdin, its output collected line by line."""

import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

MAVPROXY = shutil.which("mavproxy.py") or str(Path(sys.executable).with_name("mavproxy.py"))


class MavProxy:
    def __init__(self, port: int, workdir: Path) -> None:
        self.lines: list[str] = []
        self.p = subprocess.Popen(
            [MAVPROXY, "--master", f"udpin:127.0.0.1:{port}", "--nowait", "--state-basedir", str(workdir)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            cwd=workdir,
        )
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.p.stdout:
            self.lines.append(line.rstrip())

    def send(self, cmd: str) -> None:
        self.p.stdin.write(cmd + "\n")
        self.p.stdin.flush()

    def wait_for(self, text: str, timeout: float, since: int = 0) -> str:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for line in self.lines[since:]:
                if text in line:
                    return line
            time.sleep(0.1)
        raise AssertionError(f"MAVProxy never printed {text!r}; last lines:\n" + "\n".join(self.lines[-30:]))

    def arm(self, timeout: float = 30.0) -> None:
        """`arm throttle` until the vehicle takes it: like PX4, it refuses while its estimator has no state yet
        (the px4 profile flies on estimated feedback), and an operator simply tries again."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            mark = len(self.lines)
            self.send("arm throttle")
            retry = min(deadline, time.monotonic() + 2.0)
            while time.monotonic() < retry:
                if any("armed" in line for line in self.lines[mark:]):
                    return
                time.sleep(0.1)
        raise AssertionError("MAVProxy never armed the vehicle; last lines:\n" + "\n".join(self.lines[-30:]))

    def close(self) -> None:
        if self.p.poll() is None:
            self.p.terminate()
            try:
                self.p.wait(5)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.wait()
