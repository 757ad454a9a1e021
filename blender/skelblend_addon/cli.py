# Running the skelblend command line from Blender: finding the executable, the commands the add-on
# builds, and a background job that reads the CLI's progress lines (no bpy here, so it runs anywhere).
# Checked by tests/blender/test_addon.py through the add-on's operators.
import os
import queue
import re
import shutil
import signal
import subprocess
import threading
import time

ENV_VAR = "SKELBLEND_EXE"

# `skelblend train` on a pipe prints "  12.3% group 1/4 [0] it 40/300 ... ETA 1:23" (tools/progress.cpp),
# at most every 10 s and at the end of each stage group; on a terminal the same text after a bar.
PROGRESS_RE = re.compile(r"(\d+(?:\.\d+)?)% (.*?) ETA (\?|\d+(?::\d\d){1,2})\s*$")
GROUP_RE = re.compile(r"group (\d+)/(\d+) \[[^\]]*\] it (\d+)/(\d+)")


class CliError(Exception):
    """A failed command: its exit code and what it said on stderr."""

    def __init__(self, message, code=None, stderr=""):
        super().__init__(message)
        self.code = code
        self.stderr = stderr


def find_executable(configured=""):
    """The skelblend to run: the preference if set, else $SKELBLEND_EXE, else the one on PATH."""
    for cand, why in ((configured, "the add-on preference"), (os.environ.get(ENV_VAR, ""), "$" + ENV_VAR)):
        if cand:
            path = os.path.abspath(os.path.expanduser(cand))
            if os.path.isfile(path) and os.access(path, os.X_OK):
                return path
            raise CliError("skelblend executable %r (from %s) does not exist or is not executable" % (cand, why))
    found = shutil.which("skelblend")
    if not found:
        raise CliError(
            "skelblend executable not found: set its path in the add-on preferences, set $%s, or put it on PATH"
            % ENV_VAR)
    return found


def parse_duration(text):
    """'1:23' or '1:02:03' (tools/progress.cpp's format_duration) in seconds; None for '?'."""
    if text == "?":
        return None
    s = 0
    for part in text.split(":"):
        s = s * 60 + int(part)
    return float(s)


def parse_progress(line):
    """(fraction, eta_s or None, status text) of one progress line, or None for any other line."""
    # A terminal bar redraws with '\r'; the last redraw is the current one.
    line = line.rsplit("\r", 1)[-1]
    m = PROGRESS_RE.search(line)
    if not m:
        return None
    return float(m.group(1)) / 100.0, parse_duration(m.group(3)), m.group(2)


def format_duration(s):
    if s is None:
        return "?"
    s = max(0, int(round(s)))
    return "%d:%02d:%02d" % (s // 3600, s // 60 % 60, s % 60) if s >= 3600 else "%d:%02d" % (s // 60, s % 60)


class Job:
    """One skelblend process in the background. stderr is read by a thread, line by line; the owner
    polls `poll()` (a modal timer in Blender, or a loop in background mode). `cancel()` sends SIGTERM,
    which the CLI answers by finishing the current iteration, saving and exiting with 143."""

    def __init__(self, argv, label, cwd=None):
        self.argv = list(argv)
        self.label = label
        self.fraction = 0.0
        self.eta_s = None
        self.eta_at = time.monotonic()
        self.status = "starting"
        self.stderr_lines = []
        self.stdout = ""
        self.cancelled = False
        self.returncode = None
        self.started = time.monotonic()
        self._lines = queue.Queue()
        kwargs = {}
        if os.name == "posix":
            kwargs["start_new_session"] = True  # Ctrl-C in Blender's terminal must not reach the CLI twice
        self.proc = subprocess.Popen(self.argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     stdin=subprocess.DEVNULL, cwd=cwd, **kwargs)
        self._err_thread = threading.Thread(target=self._read_err, daemon=True)
        self._out_thread = threading.Thread(target=self._read_out, daemon=True)
        self._err_thread.start()
        self._out_thread.start()

    def _read_err(self):
        buf = b""
        while True:
            chunk = self.proc.stderr.read1(4096) if hasattr(self.proc.stderr, "read1") else self.proc.stderr.read(1)
            if not chunk:
                break
            buf += chunk
            # Lines end with '\n'; a terminal bar's redraws with '\r' are lines too.
            while True:
                cut = min((i for i in (buf.find(b"\n"), buf.find(b"\r")) if i >= 0), default=-1)
                if cut < 0:
                    break
                self._lines.put(buf[:cut].decode("utf-8", "replace"))
                buf = buf[cut + 1:]
        if buf:
            self._lines.put(buf.decode("utf-8", "replace"))

    def _read_out(self):
        self.stdout = self.proc.stdout.read().decode("utf-8", "replace")

    def poll(self):
        """Takes in what the CLI printed; True once it has exited and every line was read."""
        while True:
            try:
                line = self._lines.get_nowait()
            except queue.Empty:
                break
            p = parse_progress(line)
            if p:
                self.fraction, self.eta_s, self.status = p
                self.eta_at = time.monotonic()
            elif line.strip():
                self.stderr_lines.append(line)
        if self.proc.poll() is None:
            return False
        self._err_thread.join(timeout=5)
        self._out_thread.join(timeout=5)
        if not self._lines.empty():
            return self.poll()
        self.returncode = self.proc.returncode
        return True

    def eta_now(self):
        """The CLI's last ETA, counted down since it was printed (lines come every 10 s)."""
        if self.eta_s is None:
            return None
        return max(0.0, self.eta_s - (time.monotonic() - self.eta_at))

    def status_text(self):
        m = GROUP_RE.search(self.status)
        what = "group %s/%s it %s/%s" % m.groups() if m else self.status
        return "skelblend %s: %.1f%% %s, ETA %s (Esc cancels)" % (self.label, 100 * self.fraction, what,
                                                                 format_duration(self.eta_now()))

    def cancel(self):
        if self.proc.poll() is None:
            self.cancelled = True
            self.proc.send_signal(signal.SIGTERM)

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()

    def wait(self, timeout=None, on_progress=None, interval=0.1):
        """Blocks until the process exits (background mode, tests), calling on_progress(job) as lines come."""
        end = None if timeout is None else time.monotonic() + timeout
        while not self.poll():
            if end is not None and time.monotonic() > end:
                self.cancel()
                try:
                    self.proc.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    self.kill()
                self.poll()
                raise CliError("skelblend %s did not finish within %.0f s" % (self.label, timeout))
            if on_progress:
                on_progress(self)
            time.sleep(interval)
        return self.returncode

    def error_message(self):
        """What the user reads when the command failed: the exit code and the CLI's own error lines."""
        code = self.returncode
        if code is not None and code < 0:
            how = "was killed by signal %d" % -code
        else:
            how = "exited with code %s" % code
        lines = [l for l in self.stderr_lines if l.strip()]
        # The CLI's errors start with "[module]"; show those first, else the last lines it printed.
        errs = [l for l in lines if l.lstrip().startswith("[") and "warning" not in l] or lines[-5:]
        return "skelblend %s %s: %s" % (self.label, how, " | ".join(errs[-5:]) if errs else "(nothing on stderr)")


def sanitize_clip_name(name, taken):
    """A file stem the CLI accepts as a clip name (docs/id-map.md): no ',' or control characters, not
    all digits, not 'ramp'/'smooth', no white space at the ends, unique."""
    s = "".join("_" if (c == "," or ord(c) < 32 or c in "/\\") else c for c in name).strip()
    if not s or s.isdigit() or s.lower() in ("ramp", "smooth") or s.startswith("."):
        s = "clip_" + s.lstrip(".")
    base, i = s, 2
    while s.lower() in taken:
        s = "%s_%d" % (base, i)
        i += 1
    taken.add(s.lower())
    return s


def seconds_token(s):
    """A length for the map grammar in seconds ('2s', '0.5s'): frames = floor(s*30 + 0.5) there."""
    t = ("%.6f" % s).rstrip("0").rstrip(".")
    return t + "s"


def build_map(segments):
    """The map text from [(motion_index, seconds, shape, transition_seconds)], shape of the transition
    into the NEXT segment: 'CUT' (none), 'RAMP' or 'SMOOTH'."""
    if not segments:
        raise CliError("the map has no segments: add at least one")
    out = []
    for i, (k, secs, shape, tsecs) in enumerate(segments):
        if secs <= 0:
            raise CliError("segment %d has length %g s: it must be positive" % (i + 1, secs))
        out.append("%d:%s" % (k, seconds_token(secs)))
        if i + 1 < len(segments) and shape != "CUT":
            if tsecs <= 0:
                raise CliError("the transition after segment %d has length %g s: it must be positive" % (i + 1, tsecs))
            out.append("%s:%s" % (shape.lower(), seconds_token(tsecs)))
    return ",".join(out)
