"""Run students' notebooks under nbgrader without trusting them.

nbgrader executes a submission's cells in an ordinary Jupyter kernel with the
grader's permissions. This module puts that kernel in a box, with nothing but
the standard library, Linux and ctypes (no containers, no extra package):

* **Limits** (``resource.setrlimit``): CPU seconds per kernel, address space
  (memory), size of any file written, open files, no core dumps.
* **Files** (Landlock, Linux >= 5.13): the kernel may read the Python
  installation, the ``mcsensors`` package and the course data, and write only
  its own private working folder; the course root (solutions, gradebook,
  other students' submissions and autograded notebooks), ``/root``, ``/home``
  and ``/tmp`` are out of reach. The working folder holds copies of the
  assignment's data files but never the notebook (whose hidden tests the
  student must not read).
* **Network and signals**: with root, the kernel gets its own network
  namespace (no network at all; the grader talks to it over Unix sockets);
  otherwise Landlock (Linux >= 6.7) allows binding only the kernel's own TCP
  ports and no outgoing TCP connection. Landlock (Linux >= 6.12) also stops it
  signalling processes outside its sandbox.
* **With root** also private mount and PID namespaces: an empty, size-limited
  ``/tmp`` (the working folder lives there and vanishes with the kernel), empty
  ``/run`` and ``/dev/shm`` (no Unix sockets of the host), a ``/proc`` that
  shows only the kernel's own processes, every process the student started
  killed with the kernel, and all capabilities dropped (the kernel keeps uid 0
  but without any privilege; Landlock is what confines its files).

The grader side is :class:`SandboxedExecute`, a drop-in replacement of
nbgrader's ``Execute`` preprocessor that starts kernels through this module's
launcher and adds what must be enforced outside the kernel: a wall-clock limit
per notebook, a cap on the output kept per cell (an endless ``print`` cannot
fill the grader's memory), and recovery when a kernel dies or hangs: the cell
that killed it counts as failed, a fresh kernel replays the cells before it,
and grading goes on, so a hostile cell costs only its own points.

:func:`probe` reports what this machine supports; :func:`describe` says it in
words. ``python -m mcsensors_instructor.sandbox`` prints that report. Importing this
module works anywhere (the C library and ``resource`` are loaded when a kernel is confined); off
Linux the report says that nothing is confined.
"""

from __future__ import annotations

import copy
import ctypes
import errno
import functools
import json
import os
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

__all__ = ["Limits", "Probe", "SandboxError", "probe", "describe", "landlock_abi", "SandboxedExecute",
           "HideHiddenTests"]

KERNEL_NAME = "mcsensors-sandbox"

# ---- Linux interfaces through ctypes --------------------------------------------------------

@functools.cache
def _libc():
    """The C library, loaded when first used: ``ctypes.CDLL(None)`` fails on Windows."""
    lib = ctypes.CDLL(None, use_errno=True)
    lib.syscall.restype = ctypes.c_long
    return lib

_SYS_LANDLOCK_CREATE_RULESET, _SYS_LANDLOCK_ADD_RULE, _SYS_LANDLOCK_RESTRICT_SELF = 444, 445, 446

_FS_EXECUTE = 1 << 0
_FS_WRITE_FILE = 1 << 1
_FS_READ_FILE = 1 << 2
_FS_READ_DIR = 1 << 3
_FS_REMOVE_DIR = 1 << 4
_FS_REMOVE_FILE = 1 << 5
_FS_MAKE_CHAR = 1 << 6
_FS_MAKE_DIR = 1 << 7
_FS_MAKE_REG = 1 << 8
_FS_MAKE_SOCK = 1 << 9
_FS_MAKE_FIFO = 1 << 10
_FS_MAKE_BLOCK = 1 << 11
_FS_MAKE_SYM = 1 << 12
_FS_REFER = 1 << 13          # ABI 2
_FS_TRUNCATE = 1 << 14       # ABI 3
_FS_IOCTL_DEV = 1 << 15      # ABI 5
_NET_BIND_TCP = 1 << 0       # ABI 4
_NET_CONNECT_TCP = 1 << 1    # ABI 4
_SCOPE_ABSTRACT_UNIX = 1 << 0  # ABI 6
_SCOPE_SIGNAL = 1 << 1         # ABI 6
_RULE_PATH_BENEATH, _RULE_NET_PORT = 1, 2

_FILE_RIGHTS = _FS_EXECUTE | _FS_WRITE_FILE | _FS_READ_FILE | _FS_TRUNCATE | _FS_IOCTL_DEV

_CLONE_NEWNS, _CLONE_NEWPID, _CLONE_NEWNET = 0x00020000, 0x20000000, 0x40000000
_MS_RDONLY, _MS_NOSUID, _MS_NODEV, _MS_NOEXEC = 1, 2, 4, 8
_MS_BIND, _MS_REC, _MS_PRIVATE = 4096, 16384, 1 << 18
_PR_SET_PDEATHSIG, _PR_CAPBSET_DROP, _PR_SET_SECUREBITS = 1, 24, 28
_PR_SET_NO_NEW_PRIVS, _PR_CAP_AMBIENT, _PR_CAP_AMBIENT_CLEAR_ALL = 38, 47, 4
# NOROOT, NO_SETUID_FIXUP, KEEP_CAPS_LOCKED, NO_CAP_AMBIENT_RAISE, each with its lock bit
_SECUREBITS_LOCKDOWN = 0x01 | 0x02 | 0x04 | 0x08 | 0x20 | 0x40 | 0x80


class SandboxError(RuntimeError):
    """The sandbox itself failed (not a student's code): grading must stop, not score zero."""


class _RulesetAttr(ctypes.Structure):
    _fields_ = [("handled_access_fs", ctypes.c_uint64), ("handled_access_net", ctypes.c_uint64),
                ("scoped", ctypes.c_uint64)]


class _PathBeneath(ctypes.Structure):
    _pack_ = 1
    _fields_ = [("allowed_access", ctypes.c_uint64), ("parent_fd", ctypes.c_int32)]


class _NetPort(ctypes.Structure):
    _fields_ = [("allowed_access", ctypes.c_uint64), ("port", ctypes.c_uint64)]


class _CapHeader(ctypes.Structure):
    _fields_ = [("version", ctypes.c_uint32), ("pid", ctypes.c_int)]


class _CapData(ctypes.Structure):
    _fields_ = [("effective", ctypes.c_uint32), ("permitted", ctypes.c_uint32),
                ("inheritable", ctypes.c_uint32)]


def _check(ret, what):
    if ret < 0:
        e = ctypes.get_errno()
        raise OSError(e, f"{what}: {os.strerror(e)}")
    return ret


def landlock_abi() -> int:
    """The Landlock ABI version of the running kernel (0: not available).

    Examples
    --------
    >>> landlock_abi() >= 0
    True
    """
    if not sys.platform.startswith("linux"):
        return 0
    ret = _libc().syscall(ctypes.c_long(_SYS_LANDLOCK_CREATE_RULESET), None, ctypes.c_size_t(0),
                        ctypes.c_uint32(1))
    return max(int(ret), 0)


def _handled_fs(abi: int) -> int:
    mask = (1 << 13) - 1
    if abi >= 2:
        mask |= _FS_REFER
    if abi >= 3:
        mask |= _FS_TRUNCATE
    if abi >= 5:
        mask |= _FS_IOCTL_DEV
    return mask


def _landlock_restrict(rules, *, bind_ports=None, scoped=True) -> str:
    """Confine this thread (and what it executes) to ``rules``.

    ``rules`` is a list of ``(path, kind)``: ``"ro"`` read and execute a tree,
    ``"rw"`` everything in a tree, ``"rofile"`` read a single file, ``"rwfile"``
    read and write a single file (``/dev/null``). ``bind_ports``: ``None`` leaves
    TCP alone (the kernel has no network anyway); otherwise the TCP ports the
    kernel may bind (0: an ephemeral port), and no outgoing TCP at all.
    Returns what was enforced, in words.
    """
    abi = landlock_abi()
    if abi < 1:
        raise OSError(errno.ENOSYS, "Landlock is not available in this Linux kernel")
    fs = _handled_fs(abi)
    net = (_NET_BIND_TCP | _NET_CONNECT_TCP) if (abi >= 4 and bind_ports is not None) else 0
    scope = (_SCOPE_ABSTRACT_UNIX | _SCOPE_SIGNAL) if (abi >= 6 and scoped) else 0
    attr = _RulesetAttr(fs, net, scope)
    size = 8 if abi < 4 else (16 if abi < 6 else 24)
    fd = _check(_libc().syscall(ctypes.c_long(_SYS_LANDLOCK_CREATE_RULESET), ctypes.byref(attr),
                              ctypes.c_size_t(size), ctypes.c_uint32(0)), "landlock_create_ruleset")
    try:
        rights = {
            "ro": _FS_EXECUTE | _FS_READ_FILE | _FS_READ_DIR,
            "rw": fs & ~(_FS_MAKE_CHAR | _FS_MAKE_BLOCK),
            "rofile": _FS_READ_FILE,
            "rwfile": _FS_READ_FILE | _FS_WRITE_FILE | (_FS_TRUNCATE if abi >= 3 else 0),
            "sock": _FS_MAKE_SOCK | _FS_REMOVE_FILE | _FS_READ_DIR,
        }
        for path, kind in rules:
            try:
                pfd = os.open(path, os.O_PATH | os.O_CLOEXEC)
            except OSError:
                continue  # absent on this system
            try:
                allowed = rights[kind] & fs
                if not stat.S_ISDIR(os.fstat(pfd).st_mode):
                    allowed &= _FILE_RIGHTS
                rule = _PathBeneath(allowed, pfd)
                _check(_libc().syscall(ctypes.c_long(_SYS_LANDLOCK_ADD_RULE), ctypes.c_int(fd),
                                     ctypes.c_int(_RULE_PATH_BENEATH), ctypes.byref(rule),
                                     ctypes.c_uint32(0)), f"landlock_add_rule({path})")
            finally:
                os.close(pfd)
        for port in (bind_ports or []) if net else []:
            rule = _NetPort(_NET_BIND_TCP, int(port))
            _check(_libc().syscall(ctypes.c_long(_SYS_LANDLOCK_ADD_RULE), ctypes.c_int(fd),
                                 ctypes.c_int(_RULE_NET_PORT), ctypes.byref(rule), ctypes.c_uint32(0)),
                   f"landlock_add_rule(port {port})")
        _check(_libc().prctl(_PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0), "prctl(NO_NEW_PRIVS)")
        _check(_libc().syscall(ctypes.c_long(_SYS_LANDLOCK_RESTRICT_SELF), ctypes.c_int(fd),
                             ctypes.c_uint32(0)), "landlock_restrict_self")
    finally:
        os.close(fd)
    what = [f"Landlock ABI {abi}: files"]
    if net:
        what.append("TCP (bind own ports only, no connect)")
    if scope:
        what.append("signals and abstract sockets")
    return ", ".join(what)


def _drop_capabilities() -> None:
    """Give up every capability for good (uid 0 stays, its privileges do not)."""
    last = int(Path("/proc/sys/kernel/cap_last_cap").read_text())
    _check(_libc().prctl(_PR_SET_SECUREBITS, _SECUREBITS_LOCKDOWN, 0, 0, 0), "prctl(SECUREBITS)")
    for cap in range(last + 1):
        _check(_libc().prctl(_PR_CAPBSET_DROP, cap, 0, 0, 0), "prctl(CAPBSET_DROP)")
    _libc().prctl(_PR_CAP_AMBIENT, _PR_CAP_AMBIENT_CLEAR_ALL, 0, 0, 0)
    hdr = _CapHeader(0x20080522, 0)
    data = (_CapData * 2)()
    _check(_libc().capset(ctypes.byref(hdr), data), "capset")


def _mount(source, target, fstype, flags=0, data=None) -> None:
    enc = (lambda s: None if s is None else os.fsencode(s))
    _check(_libc().mount(enc(source), enc(target), enc(fstype), ctypes.c_ulong(flags), enc(data)),
           f"mount {target}")


def _unshare(flags) -> None:
    _check(_libc().unshare(ctypes.c_int(flags)), "unshare")


# ---- limits and the machine's abilities -----------------------------------------------------

@dataclass(frozen=True)
class Limits:
    """What one kernel may use. The per-cell time limit is nbgrader's ``Execute.timeout``."""

    cpu_seconds: int = 300          # CPU time of the kernel process (SIGXCPU, then SIGKILL 5 s later)
    memory_mb: int = 3072           # address space of each process; with cgroups, also the kernel and its children together
    processes: int = 64             # processes and threads of the kernel and its children together (cgroups)
    file_mb: int = 64               # largest file it may write
    tmp_mb: int = 256               # size of its private /tmp (root only: a tmpfs)
    open_files: int = 256


@dataclass
class Probe:
    """What the sandbox can enforce on this machine (see :func:`probe`)."""

    landlock_abi: int
    root: bool
    namespaces: bool       # private mount, PID and network namespaces (root)
    capabilities: bool     # can drop all capabilities (root)
    errors: list = field(default_factory=list)
    cgroups: bool = False  # per-kernel pids and memory cgroups (root, cgroup v1 or v2 with both controllers)

    @property
    def files(self) -> bool:
        return self.landlock_abi >= 1

    @property
    def network(self) -> str:
        if self.namespaces:
            return "none (own network namespace)"
        if self.landlock_abi >= 4:
            return "no outgoing TCP (Landlock); UDP not blocked"
        return "NOT restricted"

    @property
    def signals(self) -> bool:
        return self.namespaces or self.landlock_abi >= 6


_PROBE = None


def probe(refresh: bool = False) -> Probe:
    """Find out, in a throwaway child process, which sandbox features work here."""
    global _PROBE
    if _PROBE is not None and not refresh:
        return _PROBE
    abi = landlock_abi()
    root = hasattr(os, "geteuid") and os.geteuid() == 0
    errors = []
    ns = caps = False
    if root and sys.platform.startswith("linux"):
        tests = {
            "caps": "from mcsensors_instructor import sandbox as s\ns._drop_capabilities()\n",
            "ns": ("from mcsensors_instructor import sandbox as s\n"
                   "s._unshare(s._CLONE_NEWNS | s._CLONE_NEWPID | s._CLONE_NEWNET)\n"
                   "s._mount(None, '/', None, s._MS_REC | s._MS_PRIVATE)\n"
                   "s._mount('tmpfs', '/tmp', 'tmpfs', s._MS_NOSUID | s._MS_NODEV, 'size=1m')\n"),
        }
        ok = {}
        for name, code in tests.items():
            try:
                out = subprocess.run([sys.executable, "-I", "-c", code], capture_output=True, text=True, timeout=30)
                ok[name] = out.returncode == 0
                if out.returncode:
                    last = out.stderr.strip().splitlines()[-1] if out.stderr.strip() else f"exit {out.returncode}"
                    errors.append(f"{name}: {last}")
            except (OSError, subprocess.SubprocessError) as e:
                ok[name] = False
                errors.append(f"{name}: {e}")
        ns, caps = ok["ns"], ok["caps"]
    cg = bool(root and _cgroup_parents())
    _PROBE = Probe(abi, root, ns, caps, errors, cg)
    return _PROBE


# ---- cgroups: one budget for the kernel and all its children ---------------------------------

def _cgroup_parents() -> dict:
    """``{"pids": dir, "memory": dir}`` where this process may create child cgroups, or {}.

    cgroup v1 (one hierarchy per controller) or v2 (one hierarchy with both controllers enabled).
    """
    try:
        lines = Path("/proc/self/cgroup").read_text().splitlines()
    except OSError:
        return {}
    v1, v2 = {}, None
    for line in lines:
        _, ctrls, path = line.split(":", 2)
        for c in ctrls.split(","):
            if c in ("pids", "memory"):
                v1[c] = Path("/sys/fs/cgroup") / c / path.lstrip("/")
        if ctrls == "":
            v2 = path
    out = {}
    for c, d in v1.items():
        if os.access(d, os.W_OK) and (d / "cgroup.procs").exists():
            out[c] = d
    if len(out) == 2:
        return out
    if v2 is not None:
        for top in (Path("/sys/fs/cgroup"), Path("/sys/fs/cgroup/unified")):
            d = top / v2.lstrip("/")
            try:
                ctl = (d / "cgroup.subtree_control").read_text().split()
            except OSError:
                continue
            if {"pids", "memory"} <= set(ctl) and os.access(d, os.W_OK):
                return {"pids": d, "memory": d, "v2": d}
    return {}


def _make_cgroups(name: str, lim: Limits) -> list[Path]:
    """Create the kernel's cgroups with their limits; returns their folders (empty: not possible)."""
    parents = _cgroup_parents()
    if not parents:
        return []
    made = []
    try:
        if "v2" in parents:
            d = parents["v2"] / name
            d.mkdir()
            made.append(d)
            (d / "pids.max").write_text(str(lim.processes))
            (d / "memory.max").write_text(str(lim.memory_mb * 2**20))
            (d / "memory.swap.max").write_text("0") if (d / "memory.swap.max").exists() else None
        else:
            for c in ("pids", "memory"):
                d = parents[c] / name
                d.mkdir()
                made.append(d)
            (parents["pids"] / name / "pids.max").write_text(str(lim.processes))
            (parents["memory"] / name / "memory.limit_in_bytes").write_text(str(lim.memory_mb * 2**20))
    except OSError:
        _remove_cgroups(made)
        return []
    return made


def _remove_cgroups(dirs) -> None:
    """Kill what is left in the cgroups and remove them."""
    for d in dirs:
        for _ in range(20):
            try:
                pids = [int(x) for x in (Path(d) / "cgroup.procs").read_text().split()]
            except OSError:
                break
            if not pids:
                break
            for pid in pids:
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
            time.sleep(0.05)
        try:
            os.rmdir(d)
        except OSError:
            pass


def describe(p: Probe | None = None, limits: Limits | None = None) -> str:
    """One paragraph for the instructor: what the sandbox enforces here, and what it cannot.

    Examples
    --------
    >>> print(describe(Probe(landlock_abi=0, root=False, namespaces=False, capabilities=False)))
    ... # doctest: +NORMALIZE_WHITESPACE
    sandbox: limits per kernel: 300 s CPU, 3072 MiB memory, 64 MiB per file, 256 open files;
    kernel and children together: NOT limited (cgroups need root);
    files: NOT confined (Landlock needs Linux >= 5.13); network: NOT restricted; signals: NOT confined
    """
    p = p or probe()
    lim = limits or Limits()
    lines = [f"limits per kernel: {lim.cpu_seconds} s CPU, {lim.memory_mb} MiB memory, "
             f"{lim.file_mb} MiB per file, {lim.open_files} open files"]
    if p.cgroups:
        lines.append(f"kernel and children together: at most {lim.processes} processes and {lim.memory_mb} MiB (cgroups)")
    else:
        lines.append("kernel and children together: NOT limited (cgroups need root)")
    if p.files:
        lines.append("files: read only Python, mcsensors and the course data; write only a private folder")
    else:
        lines.append("files: NOT confined (Landlock needs Linux >= 5.13)")
    lines.append(f"network: {p.network}")
    lines.append("signals: " + ("only its own processes" if p.signals else "NOT confined"))
    if p.namespaces:
        lines.append(f"root: private /tmp ({lim.tmp_mb} MiB), /run, /dev/shm and /proc; "
                     "student processes die with the kernel")
    elif p.root:
        lines.append("root, no namespaces (" + "; ".join(p.errors or ["unshare failed"]) + "): "
                     "student processes left behind are killed after each notebook")
    if p.root:
        lines.append("all capabilities dropped" if p.capabilities
                     else "capabilities NOT dropped (a kernel could lift its own limits)")
    return "sandbox: " + "; ".join(lines)


# ---- what the kernel may read ---------------------------------------------------------------

def _etc_rules() -> list:
    """World-readable files of /etc one by one (uid 0 would otherwise read /etc/shadow)."""
    rules = []
    for top, dirs, files in os.walk("/etc"):
        keep = []
        for d in dirs:
            try:
                m = os.stat(os.path.join(top, d)).st_mode
            except OSError:
                continue
            if m & stat.S_IROTH and m & stat.S_IXOTH:
                keep.append(d)
        dirs[:] = keep
        for f in files:
            p = os.path.join(top, f)
            try:
                m = os.stat(p).st_mode
            except OSError:
                continue
            if stat.S_ISREG(m) and m & stat.S_IROTH:
                rules.append((p, "rofile"))
    return rules


def read_paths(forbidden=(), library=None) -> list:
    """The trees a sandboxed kernel may read: Python, site-packages, mcsensors, the course data.

    A candidate that contains one of ``forbidden`` (the course root, the
    submissions) is left out. ``library`` replaces the installed ``mcsensors``
    (and the ``sys.path`` entry it was found through) by another copy: the
    grader's copy without the answers (:func:`mcsensors_instructor.verdicts.stub_library`),
    so that the real one cannot even be read.
    """
    import mcsensors

    real = Path(mcsensors.__file__).resolve().parent
    cands = {sys.prefix, sys.base_prefix, sys.exec_prefix, os.path.dirname(os.path.realpath(sys.executable))}
    cands.update(p for p in sys.path if p and os.path.isdir(p))
    if library is None:
        cands.add(str(real))
    else:
        cands = {c for c in cands if os.path.realpath(c) not in (str(real), str(real.parent))}
        cands.add(str(library))
    try:
        from mcsensors import datasets

        cands.add(str(datasets.data_dir()))
    except (ImportError, FileNotFoundError):
        pass
    bad = [os.path.realpath(f) for f in forbidden]
    out = []
    for c in sorted({os.path.realpath(c) for c in cands}):
        if any(b == c or b.startswith(c.rstrip("/") + "/") for b in bad):
            continue  # e.g. '' or the course root on sys.path
        out.append(c)
    system = [p for p in ("/usr", "/lib", "/lib32", "/lib64", "/libx32", "/bin", "/sbin", "/proc", "/sys")
              if os.path.exists(p)]
    return [(p, "ro") for p in system + out]


# ---- the kernel launcher --------------------------------------------------------------------

_ENV_KEEP = ("PATH", "LANG", "LANGUAGE", "LC_ALL", "LC_CTYPE", "LC_NUMERIC", "TZ", "VIRTUAL_ENV",
             "MCSENSORS_DATA", "NBGRADER_EXECUTION", "JPY_SESSION_NAME", "JPY_PARENT_PID", "PYTHONHASHSEED")


def _set_limits(lim: dict) -> None:
    import resource  # Unix only, like everything that confines a kernel

    cpu = int(lim["cpu_seconds"])
    resource.setrlimit(resource.RLIMIT_CPU, (cpu, cpu + 5))
    mem = int(lim["memory_mb"]) * 2**20
    resource.setrlimit(resource.RLIMIT_AS, (mem, mem))
    fsz = int(lim["file_mb"]) * 2**20
    resource.setrlimit(resource.RLIMIT_FSIZE, (fsz, fsz))
    nof = int(lim["open_files"])
    resource.setrlimit(resource.RLIMIT_NOFILE, (nof, nof))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))


def _shadows(name: str, here: Path) -> bool:
    """Would a file or folder ``name`` in the kernel's folder hide an installed module?"""
    stem = name[:-3] if name.endswith(".py") else name
    if not stem.isidentifier():
        return False
    if stem in sys.builtin_module_names or stem in getattr(sys, "stdlib_module_names", ()):
        return True
    for p in sys.path:
        if not p or os.path.abspath(p) == str(here):
            continue
        q = Path(p)
        if (q / stem).exists() or (q / f"{stem}.py").exists() or any(q.glob(f"{stem}.*.so")):
            return True
    return False


def _copy_work(src: Path, dest: Path) -> None:
    """The assignment's files, without notebooks (their hidden tests), links, or modules that
    would hide installed ones (a submitted ``mcsensors/grading.py`` must not replace the tests' helpers)."""
    if not src.is_dir():
        return
    for p in sorted(src.rglob("*")):
        rel = p.relative_to(src)
        if p.is_symlink() or p.suffix == ".ipynb" or any(part.startswith(".") for part in rel.parts):
            continue
        if _shadows(rel.parts[0], src):
            continue
        if p.is_dir():
            (dest / rel).mkdir(parents=True, exist_ok=True)
        elif p.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(p, dest / rel)


def _prepare_private(cfg: dict, base: Path, conn: dict, work_src: Path) -> tuple[dict, str]:
    for sub in ("work", "home", "tmp", "runtime", "home/.config/matplotlib"):
        (base / sub).mkdir(parents=True, exist_ok=True)
    _copy_work(work_src, base / "work")
    for f in cfg.get("mpl_cache") or []:
        try:
            shutil.copyfile(f, base / "home/.config/matplotlib" / os.path.basename(f))
        except OSError:
            pass
    cf = base / "runtime" / "kernel.json"
    cf.write_text(json.dumps(conn))
    os.chmod(cf, 0o600)
    env = {k: os.environ[k] for k in _ENV_KEEP if k in os.environ}
    env.update(cfg.get("env") or {})
    if cfg.get("grading_inputs") is not None:  # the hidden checks' questions (verdicts.py), no answers
        (base / "grading-inputs.json").write_text(json.dumps(cfg["grading_inputs"]))
        env["MCSENSORS_GRADING_INPUTS"] = str(base / "grading-inputs.json")
    if cfg.get("library"):
        env["PYTHONPATH"] = cfg["library"]
    if cfg.get("startup"):  # runs in the kernel before any cell of the student's
        d = base / "home/.ipython/profile_default/startup"
        d.mkdir(parents=True, exist_ok=True)
        (d / "00-mcsensors-grading.py").write_text(cfg["startup"])
    env.update(HOME=str(base / "home"), TMPDIR=str(base / "tmp"), IPYTHONDIR=str(base / "home/.ipython"),
               MPLCONFIGDIR=str(base / "home/.config/matplotlib"), JUPYTER_RUNTIME_DIR=str(base / "runtime"),
               JUPYTER_CONFIG_DIR=str(base / "home/.jupyter"), JUPYTER_DATA_DIR=str(base / "home/.local"),
               XDG_CACHE_HOME=str(base / "home/.cache"), MPLBACKEND="agg", PYTHONDONTWRITEBYTECODE="1",
               OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1",
               MCSENSORS_SANDBOXED="1")
    return env, str(cf)


def _restrict_and_exec(cfg: dict, base: Path, env: dict, cf: str, kernel_args: list, conn: dict) -> None:
    # the kernel's own stdout/stderr (not the notebook's: that goes over ZeroMQ) must not reach the
    # grader's terminal: `os.system("yes")` would flood it
    log = os.open(base / "kernel.log", os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    null = os.open("/dev/null", os.O_RDONLY)
    os.dup2(null, 0)
    os.dup2(log, 1)
    os.dup2(log, 2)
    os.close(log)
    os.close(null)
    _set_limits(cfg["limits"])
    os.chdir(base / "work")
    if cfg.get("drop_capabilities"):
        _drop_capabilities()
    if cfg.get("landlock"):
        rules = [tuple(r) for r in cfg["read_paths"]] + [(str(base), "rw")]
        rules += [(p, "rwfile") for p in ("/dev/null", "/dev/zero", "/dev/full", "/dev/random", "/dev/urandom")]
        rules += [tuple(r) for r in cfg.get("etc_rules") or []]
        if cfg.get("ipc_dir"):
            rules.append((cfg["ipc_dir"], "sock"))
        ports = None
        if conn.get("transport", "tcp") == "tcp":
            ports = [conn[k] for k in ("shell_port", "iopub_port", "stdin_port", "control_port", "hb_port")] + [0]
        _landlock_restrict(rules, bind_ports=ports)
    os.execve(sys.executable, [sys.executable, "-m", "ipykernel_launcher", "-f", cf, *kernel_args], env)


def launch(argv=None) -> int:
    """``python -m mcsensors_instructor.sandbox kernel CONFIG -f CONNECTION_FILE [kernel args]``."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if len(argv) < 4 or argv[0] != "kernel" or argv[2] != "-f":
        print("usage: python -m mcsensors_instructor.sandbox kernel CONFIG -f CONNECTION_FILE [ARGS]", file=sys.stderr)
        return 2
    cfg = json.loads(Path(argv[1]).read_text())
    conn = json.loads(Path(argv[3]).read_text())
    for d in cfg.get("cgroups") or []:  # before anything forks: every process of the kernel is counted
        Path(d, "cgroup.procs").write_text(str(os.getpid()))
    kernel_args = argv[4:]
    work_src = Path.cwd()
    if not cfg.get("namespaces"):
        base = Path(cfg["private_dir"])
        env, cf = _prepare_private(cfg, base, conn, work_src)
        _restrict_and_exec(cfg, base, env, cf, kernel_args, conn)
        return 1  # not reached

    _unshare(_CLONE_NEWNS | _CLONE_NEWPID | (_CLONE_NEWNET if cfg.get("ipc_dir") else 0))
    _mount(None, "/", None, _MS_REC | _MS_PRIVATE)
    # /tmp is about to be replaced: keep hold of the folders that may live there (after unshare,
    # so that they belong to the new mount namespace)
    ipc_fd = os.open(cfg["ipc_dir"], os.O_PATH | os.O_DIRECTORY) if cfg.get("ipc_dir") else None
    work_fd = os.open(work_src, os.O_RDONLY | os.O_DIRECTORY)
    work_src = Path(f"/proc/self/fd/{work_fd}")
    masked = [(d, size) for d, size in (("/tmp", f"{int(cfg['limits']['tmp_mb'])}m"), ("/var/tmp", "1m"),
                                        ("/run", "1m"), ("/dev/shm", "1m"))
              if os.path.isdir(d) and not os.path.islink(d)]
    # readable trees that live below a masked folder (a clone of the course in /tmp: its .venv and
    # mcsensors) are bound back into place, or the kernel could not even find its Python
    keep = [(p, os.open(p, os.O_PATH | os.O_DIRECTORY)) for p, _ in cfg.get("read_paths") or []
            if any(p.startswith(d + "/") for d, _ in masked) and os.path.isdir(p)]
    for d, size in masked:
        _mount("tmpfs", d, "tmpfs", _MS_NOSUID | _MS_NODEV, f"size={size},mode=1777")
    for p, fd in keep:
        os.makedirs(p, exist_ok=True)
        _mount(f"/proc/self/fd/{fd}", p, None, _MS_BIND | _MS_REC)
        os.close(fd)
    if ipc_fd is not None:
        os.mkdir("/tmp/.ipc", 0o700)
        _mount(f"/proc/self/fd/{ipc_fd}", "/tmp/.ipc", None, _MS_BIND)
        os.close(ipc_fd)
        conn = dict(conn, ip="/tmp/.ipc/" + os.path.basename(conn["ip"]))
        cfg = dict(cfg, ipc_dir="/tmp/.ipc")
    base = Path("/tmp/sandbox")
    base.mkdir(mode=0o700)
    pid = os.fork()
    if pid == 0:  # pid 1 of the new PID namespace: becomes the kernel
        try:
            _libc().prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
            _mount("proc", "/proc", "proc", _MS_NOSUID | _MS_NODEV | _MS_NOEXEC)
            env, cf = _prepare_private(cfg, base, conn, work_src)
            _restrict_and_exec(cfg, base, env, cf, kernel_args, conn)
        except BaseException as e:  # noqa: BLE001 (report and leave; the grader sees a dead kernel)
            print(f"mcsensors_instructor.sandbox: could not start the kernel: {e}", file=sys.stderr, flush=True)
        os._exit(1)
    # the launcher stays in the grader's PID namespace: it passes on termination and waits; if the
    # grader dies, the kernel goes too (the kernel cannot watch a parent outside its namespace)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # interrupts reach the kernel through its process group
    parent = os.getppid()

    def _pass_on(signum, frame):
        try:
            os.kill(pid, signum)
        except ProcessLookupError:
            pass

    for s in (signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT):
        signal.signal(s, _pass_on)
    while True:
        try:
            done, status = os.waitpid(pid, os.WNOHANG)
        except ChildProcessError:
            return 1
        if done:
            return os.waitstatus_to_exitcode(status) if status else 0
        if os.getppid() != parent:
            _pass_on(signal.SIGKILL, None)
        time.sleep(0.2)


_PR_SET_CHILD_SUBREAPER = 36


def _children() -> set:
    """Pids of this process's children."""
    me, kids = os.getpid(), set()
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            stat_line = Path(f"/proc/{d}/stat").read_text()
        except OSError:
            continue
        if int(stat_line.rsplit(")", 1)[1].split()[1]) == me:
            kids.add(int(d))
    return kids


def _reap_strays(keep=()) -> int:
    """Kill and reap this process's children not in ``keep`` (orphans come here as a subreaper)."""
    killed = 0
    for _ in range(10):
        kids = _children() - set(keep)
        if not kids:
            break
        for pid in kids:
            try:
                os.kill(pid, signal.SIGKILL)
                killed += 1
            except ProcessLookupError:
                pass
        for pid in kids:
            try:
                os.waitpid(pid, 0)
            except ChildProcessError:
                pass
    return killed


_STUBS: dict = {}


def _stubbed_library(forbidden: dict) -> Path:
    """The library without ``forbidden``, made once per grading process and assignment."""
    import atexit

    from .verdicts import stub_library

    key = repr(sorted((k, tuple(v)) for k, v in forbidden.items()))
    if key not in _STUBS:
        if not _STUBS:
            base = Path(tempfile.mkdtemp(prefix="mcs-stubs-"))
            os.chmod(base, 0o755)
            _STUBS["base"] = base
            atexit.register(shutil.rmtree, base, True)
        _STUBS[key] = stub_library(_STUBS["base"] / f"lib{len(_STUBS)}", forbidden)[0]
    return _STUBS[key]


def verdicts_startup(plan) -> str:
    from .verdicts import kernel_startup

    return kernel_startup(plan)


def _kernelspec_dir(run_dir: Path, cfg_path: Path) -> Path:
    d = run_dir / "kernels" / KERNEL_NAME
    d.mkdir(parents=True, exist_ok=True)
    spec = {"argv": [sys.executable, "-I", "-m", "mcsensors_instructor.sandbox", "kernel", str(cfg_path),
                     "-f", "{connection_file}"],
            "display_name": "Python 3 (mcsensors sandbox)", "language": "python", "interrupt_mode": "signal",
            "metadata": {"debugger": False}}
    (d / "kernel.json").write_text(json.dumps(spec, indent=1))
    return run_dir / "kernels"


# ---- the nbgrader side ----------------------------------------------------------------------

def _make_preprocessors():
    """Define the nbgrader preprocessors (nbgrader is imported only when they are used)."""
    from jupyter_client.kernelspec import KernelSpecManager
    from nbclient.exceptions import CellTimeoutError, DeadKernelError
    from nbclient.client import NotebookClient
    from nbformat import NotebookNode
    from nbgrader.preprocessors import Execute, NbGraderPreprocessor
    from traitlets import Bool, Integer, List, Unicode

    def _timed_out(cell):
        return any(o.get("output_type") == "error" and o.get("ename") == "CellTimeoutError"
                   for o in cell.get("outputs", []))

    class _SandboxedExecute(Execute):
        """nbgrader's ``Execute``, with each kernel in the sandbox (see the module docstring)."""

        sandbox = Unicode("auto", help="auto: what the machine offers; require: refuse to grade "
                          "without Landlock; off: plain kernels (grader-side limits stay)").tag(config=True)
        cpu_seconds = Integer(Limits.cpu_seconds, help="CPU seconds per kernel").tag(config=True)
        memory_mb = Integer(Limits.memory_mb, help="address space per process, and (cgroups) memory of the "
                            "kernel and its children together, MiB").tag(config=True)
        processes = Integer(Limits.processes, help="processes of the kernel and its children together "
                            "(cgroups)").tag(config=True)
        file_mb = Integer(Limits.file_mb, help="largest file a kernel may write, MiB").tag(config=True)
        tmp_mb = Integer(Limits.tmp_mb, help="private /tmp per kernel, MiB (root)").tag(config=True)
        notebook_timeout = Integer(900, help="wall-clock seconds per notebook; later cells fail").tag(config=True)
        max_output_bytes = Integer(200_000, help="output kept per cell; errors are always kept").tag(config=True)
        max_restarts = Integer(3, help="fresh kernels per notebook after a death or a hang").tag(config=True)
        namespaces = Bool(True, help="with root, use private mount, PID and network namespaces").tag(config=True)
        progress = Bool(False, help="print a line per notebook on stderr (for course.py)").tag(config=True)
        forbidden_paths = List(Unicode(), help="folders a kernel must never read (besides the course root, "
                               "which is the working directory)").tag(config=True)
        secret_file = Unicode("", help="the course secret hidden checks draw their inputs from (default: "
                              "MCSENSORS_SECRET, else ~/.config/mcsensors/course-secret)").tag(config=True)
        source_directory = Unicode("solutions", help="where solutions/<assignment>/checks.py live, "
                                   "relative to the course root").tag(config=True)

        # -- kernel start ------------------------------------------------------------------
        def _setup_sandbox(self):
            mode = self.sandbox
            if mode not in ("auto", "require", "off"):
                raise ValueError(f"SandboxedExecute.sandbox must be auto, require or off, not {mode!r}")
            if mode == "off":
                self._sb = None
                return
            p = probe()
            if not self.namespaces and p.namespaces:
                p = Probe(p.landlock_abi, p.root, False, p.capabilities, p.errors, p.cgroups)
            if mode == "require" and not p.files:
                raise RuntimeError("the sandbox needs Landlock (Linux >= 5.13), which this kernel lacks; "
                                   "grade in a container, or pass --sandbox=off to grade unconfined")
            run = Path(tempfile.mkdtemp(prefix="mcs-sb-"))
            os.chmod(run, 0o755)
            forbidden = [os.getcwd()] + [str(Path(x).resolve()) for x in self.forbidden_paths]
            mpl = []
            try:
                import matplotlib

                mpl = [str(f) for f in Path(matplotlib.get_cachedir()).glob("fontlist-*.json")]
            except Exception:  # noqa: BLE001 (matplotlib is optional for the sandbox)
                pass
            if not p.namespaces and sys.platform.startswith("linux"):
                # orphans of a kernel (a student's background process) become our children: see
                # _reap_strays; with namespaces they die with the kernel's PID namespace instead
                _libc().prctl(_PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0)
            self._sb = dict(run=run, probe=p, count=0, forbidden=forbidden, mpl=mpl,
                            read=read_paths(forbidden, library=self._library),
                            etc=_etc_rules() if p.root else [("/etc", "ro")])

        def _kernel_config(self):
            sb = self._sb
            sb["count"] += 1
            n = sb["count"]
            p = sb["probe"]
            # the hidden checks' inputs travel inside this file: with namespaces the kernel's /tmp is new
            cfg = dict(limits=dict(cpu_seconds=self.cpu_seconds, memory_mb=self.memory_mb, file_mb=self.file_mb,
                                   tmp_mb=self.tmp_mb, open_files=Limits.open_files),
                       namespaces=p.namespaces, drop_capabilities=p.capabilities, landlock=p.files,
                       read_paths=sb["read"], etc_rules=sb["etc"], mpl_cache=sb["mpl"], env=self._grading_env(),
                       grading_inputs=self._plan.inputs() if self._plan is not None else None,
                       library=str(self._library) if self._library else None,
                       startup=verdicts_startup(self._plan))
            ipc = None
            if p.namespaces:
                ipc = sb["run"] / f"ipc{n}"
                ipc.mkdir(mode=0o700)
                cfg["ipc_dir"] = str(ipc)
            else:
                priv = sb["run"] / f"kernel{n}"
                priv.mkdir(mode=0o700)
                cfg["private_dir"] = str(priv)
            if p.cgroups:
                lim = Limits(cpu_seconds=self.cpu_seconds, memory_mb=self.memory_mb, processes=self.processes)
                sb["cgroups"] = _make_cgroups(f"mcsensors-{os.getpid()}-{n}-{os.urandom(3).hex()}", lim)
                cfg["cgroups"] = [str(d) for d in sb["cgroups"]]
            path = sb["run"] / f"kernel{n}.json"
            path.write_text(json.dumps(cfg))
            return path, ipc

        def create_kernel_manager(self):
            if getattr(self, "_sb", None) is None:
                return super().create_kernel_manager()
            if not self._sb["probe"].namespaces and sys.platform.startswith("linux"):
                self._sb["children"] = _children()  # ours before this kernel: never reaped
            cfg_path, ipc = self._kernel_config()
            ksm = KernelSpecManager(kernel_dirs=[str(_kernelspec_dir(self._sb["run"] / cfg_path.stem, cfg_path))])
            kw = dict(kernel_name=KERNEL_NAME, kernel_spec_manager=ksm, config=self.config)
            if ipc is not None:
                kw.update(transport="ipc", ip=str(ipc / "k"))
            self.km = self.kernel_manager_class(**kw)
            return self.km

        # -- hidden checks (mcsensors_instructor.verdicts) --------------------------------------
        def _make_plan(self):
            """The hidden inputs of this notebook, drawn from the course secret (None: no checks)."""
            from . import verdicts

            nbg = self.resources.get("nbgrader", {})
            a = nbg.get("assignment")
            if not a:
                return None
            src = Path(os.getcwd()) / self.source_directory / a
            if not (src / verdicts.CHECKS_FILE).is_file():
                return None
            secret = verdicts.load_secret(self.secret_file or None)  # MissingSecret stops grading
            return verdicts.plan(src, a, str(nbg.get("student", "")), secret)

        def _grading_env(self):
            env = {}
            if self._library is not None:
                from mcsensors import datasets

                env["MCSENSORS_DATA"] = str(datasets.data_dir())  # the stubbed copy lives elsewhere
            return env

        # -- output cap ----------------------------------------------------------------------
        def output(self, outs, msg, display_id, cell_index):
            kind = msg["msg_type"]
            content = msg.get("content", {})
            from mcsensors.grading import ANSWERS_MIME

            if kind == "display_data" and ANSWERS_MIME in content.get("data", {}):
                # answer reports are what the verdicts are made of: their own, larger budget
                size = len(json.dumps(content.get("data", {}).get(ANSWERS_MIME), default=str))
                used = getattr(self, "_answer_bytes", 0)
                self._answer_bytes = used + size
                if self._answer_bytes <= 6_000_000:
                    return super().output(outs, msg, display_id, cell_index)
                return self._truncation_note(outs)
            size = len(json.dumps(content, default=str)) if kind != "stream" else len(content.get("text", ""))
            used = getattr(self, "_out_bytes", 0)
            self._out_bytes = used + size
            if self._out_bytes <= self.max_output_bytes:
                return super().output(outs, msg, display_id, cell_index)
            if kind == "stream" and used < self.max_output_bytes:  # keep the part within the budget
                msg = copy.deepcopy(msg)
                msg["content"]["text"] = content["text"][: self.max_output_bytes - used]
                super().output(outs, msg, display_id, cell_index)
                if content.get("name") != "stderr":
                    return self._truncation_note(outs)
            grading = kind == "error" or kind == "execute_result" or (
                kind == "stream" and content.get("name") == "stderr")
            if grading:  # they decide the grade: keep them, shortened
                msg = copy.deepcopy(msg)
                c = msg["content"]
                if kind == "stream":
                    c["text"] = c["text"][:2000]
                elif kind == "error":
                    c["evalue"] = str(c.get("evalue", ""))[:2000]
                    c["traceback"] = [str(t)[:2000] for t in c.get("traceback", [])[:50]]
                else:
                    c["data"] = {k: str(v)[:2000] for k, v in c.get("data", {}).items() if k == "text/plain"}
                return super().output(outs, msg, display_id, cell_index)
            return self._truncation_note(outs)

        def _truncation_note(self, outs):
            if not getattr(self, "_out_noted", False):
                self._out_noted = True
                outs.append(NotebookNode(output_type="stream", name="stdout",
                                         text=f"\n... output truncated by the grader after "
                                              f"{self.max_output_bytes} bytes ...\n"))
            return None

        # -- the notebook, surviving dead and hung kernels --------------------------------------
        def _fail(self, cell, ename, evalue):  # noqa: D401 (the cell gets an error: no points)
            if cell.cell_type != "code":
                return
            cell.outputs = list(cell.get("outputs", [])) + [NotebookNode(
                output_type="error", ename=ename, evalue=evalue, traceback=[f"{ename}: {evalue}"])]

        def _run_cell(self, cell, resources, index):
            self._out_bytes = 0
            self._out_noted = False
            self._current = index
            return self.preprocess_cell(cell, resources, index)

        def preprocess(self, nb, resources=None, km=None):
            NotebookClient.__init__(self, nb, km)
            self.reset_execution_trackers()
            self._check_assign_resources(resources)
            from . import verdicts

            self._gdir = Path(tempfile.mkdtemp(prefix="mcs-grade-"))
            os.chmod(self._gdir, 0o755)
            self._library = None
            try:
                self._plan = self._make_plan()
                if self._plan is not None and self._plan.forbidden:
                    self._library = _stubbed_library(self._plan.forbidden)
                self._setup_sandbox()
            except BaseException:
                shutil.rmtree(self._gdir, ignore_errors=True)
                raise
            if self._sb is not None:
                self.shutdown_kernel = "immediate"  # nothing in a sandboxed kernel is worth a clean exit
            # nbclient skips cells tagged "skip-execution", and a skipped test cell has no error: full
            # marks. nbgrader restores a test cell's source, not its tags; so no tag skips anything here.
            self.skip_cells_with_tag = f"mcsensors-never-{os.urandom(8).hex()}"
            t0 = time.monotonic()
            deadline = t0 + self.notebook_timeout
            cells = self.nb.cells
            start, restarts, failed = 0, 0, set()
            try:
                while True:
                    self.km = None
                    self.kc = None
                    kernel_kwargs = {"env": {**os.environ,
                                             "JPY_SESSION_NAME": self.resources.get("metadata", {}).get("filename", "")}}
                    if self._sb is None:  # plain kernel: the same inputs and library, by environment
                        kernel_kwargs["env"].update(self._grading_env())
                        if self._plan is not None:
                            f = self._gdir / "grading-inputs.json"
                            f.write_text(json.dumps(self._plan.inputs()))
                            kernel_kwargs["env"]["MCSENSORS_GRADING_INPUTS"] = str(f)
                        if self._library is not None:
                            kernel_kwargs["env"]["PYTHONPATH"] = str(self._library)
                    self._current = None
                    try:
                        with self.setup_kernel(**kernel_kwargs):
                            info = self.wait_for_reply(self.kc.kernel_info())
                            self.nb.metadata["language_info"] = info["content"]["language_info"]
                            for i in range(start):  # replay after a restart; outputs are already recorded
                                if i not in failed and cells[i].cell_type == "code" and not _timed_out(cells[i]):
                                    kept = cells[i]
                                    self._run_cell(copy.deepcopy(kept), resources, i)
                                    cells[i] = kept
                            for index in range(start, len(cells)):
                                if time.monotonic() > deadline:
                                    for c in cells[index:]:
                                        self._fail(c, "NotebookTimeout", f"the notebook used up its "
                                                   f"{self.notebook_timeout} s; this cell was not run")
                                    break
                                self._run_cell(cells[index], resources, index)
                        break
                    except (DeadKernelError, CellTimeoutError, RuntimeError, TimeoutError) as e:
                        idx = self._current
                        if idx is None and start == 0:
                            # nothing of the student's has run yet: the grader's set-up is at fault,
                            # and a zero would hide it (every notebook would score nothing)
                            raise SandboxError(
                                f"the sandboxed kernel did not start ({type(e).__name__}: {e}); no student "
                                f"code had run. Check the sandbox with `python -m mcsensors_instructor.sandbox`, or "
                                f"grade with --sandbox=off to see whether the sandbox is the cause") from e
                        if idx is None or idx < start:  # died while restarting or replaying
                            for c in cells[start:]:
                                self._fail(c, "KernelDied", "the kernel could not be (re)started; not run")
                            self.log.error("kernel failed at start-up or replay: %s", e)
                            break
                        self._fail(cells[idx], "KernelDied" if isinstance(e, DeadKernelError) else "CellTimeoutError",
                                   "this cell killed or hung the kernel; the grader restarted it")
                        failed.add(idx)
                        start = idx + 1
                        restarts += 1
                        if restarts > self.max_restarts:
                            for c in cells[start:]:
                                self._fail(c, "KernelDied", "too many kernel restarts; this cell was not run")
                            break
                    finally:
                        self._cleanup_after_kernel()
            finally:
                if getattr(self, "_sb", None):
                    shutil.rmtree(self._sb["run"], ignore_errors=True)
                shutil.rmtree(self._gdir, ignore_errors=True)
            # the verdicts, decided here in the grader's process, and the grade rule for every test cell
            verdicts.apply(self.nb, self._plan)
            self.set_widgets_metadata()
            if self.progress:
                nbg = self.resources.get("nbgrader", {})
                print(f"mcsensors-progress {nbg.get('student', '?')} {nbg.get('assignment', '?')} "
                      f"{time.monotonic() - t0:.1f}", file=sys.stderr, flush=True)
            return self.nb, self.resources

        def _cleanup_after_kernel(self):
            try:
                if self.km is not None and self.km.has_kernel:
                    self._shutdown_now()
            except Exception as e:  # noqa: BLE001
                self.log.warning("could not stop a kernel: %s", e)
            self.km = None
            self.kc = None
            sb = getattr(self, "_sb", None)
            if sb is not None and sb.get("cgroups"):
                _remove_cgroups(sb.pop("cgroups"))
            if sb is not None and not sb["probe"].namespaces:
                n = _reap_strays(keep=sb.get("children", ()))
                if n:
                    self.log.warning("killed %d process(es) a student's code left behind", n)

        def _shutdown_now(self):
            from jupyter_core.utils import run_sync

            run_sync(self.km.shutdown_kernel)(now=True)

    class _HideHiddenTests(NbGraderPreprocessor):
        """For feedback: hidden tests out of the code, out of tracebacks and out of test outputs.

        nbgrader's feedback shows the autograded notebook as graded, hidden tests
        included. This removes the ``### BEGIN/END HIDDEN TESTS`` regions from
        every cell, and in cells that had such a region keeps only the verdict
        of each error (``AssertionError: K_a[1] is 2, expected 2.5``), dropping
        the traceback (it quotes the test's lines) and any other output (a
        student's function could print its caller's code).
        """

        begin = Unicode("BEGIN HIDDEN TESTS").tag(config=True)
        end = Unicode("END HIDDEN TESTS").tag(config=True)
        note = Unicode("# (hidden tests not shown)").tag(config=True)

        def preprocess(self, nb, resources):
            # every line of every hidden region, so that no output quotes one, whatever carries it (an
            # error message built from the cell's source, a student's function printing its caller)
            self._hidden = set()
            for c in nb.cells:
                inside = False
                for line in c.source.split("\n"):
                    if self.begin in line:
                        inside = True
                    elif self.end in line:
                        inside = False
                    elif inside and len(line.strip()) >= 8:
                        self._hidden.add(line.strip())
            return super().preprocess(nb, resources)

        def _scrub(self, text: str) -> str:
            return "\n".join("(hidden test line removed)" if line.strip() in self._hidden
                             or any(h in line for h in self._hidden if len(h) >= 20) else line
                             for line in str(text).split("\n"))

        def preprocess_cell(self, cell, resources, index):
            if self.begin not in cell.source:
                if cell.cell_type == "code" and getattr(self, "_hidden", None):
                    for o in cell.get("outputs", []):
                        if o.output_type == "error":
                            o.evalue = self._scrub(o.evalue)
                            o.traceback = [self._scrub(t) for t in o.get("traceback", [])]
                        elif o.output_type == "stream":
                            o.text = self._scrub(o.text)
                return cell, resources
            lines, inside, kept = cell.source.split("\n"), False, []
            for line in lines:
                if self.begin in line:
                    inside = True
                    kept.append(line[: len(line) - len(line.lstrip())] + self.note)
                elif self.end in line:
                    inside = False
                elif not inside:
                    kept.append(line)
            cell.source = "\n".join(kept)
            if cell.cell_type == "code":
                outs = []
                for o in cell.get("outputs", []):
                    if o.output_type == "error":
                        ev = self._scrub(o.evalue) if getattr(self, "_hidden", None) else o.evalue
                        outs.append(NotebookNode(output_type="error", ename=o.ename, evalue=ev,
                                                 traceback=[f"{o.ename}: {ev}"]))
                cell.outputs = outs
            return cell, resources

    return _SandboxedExecute, _HideHiddenTests


def __getattr__(name):
    if name in ("SandboxedExecute", "HideHiddenTests"):
        se, hh = _make_preprocessors()
        globals().update(SandboxedExecute=se, HideHiddenTests=hh)
        se.__name__ = se.__qualname__ = "SandboxedExecute"
        hh.__name__ = hh.__qualname__ = "HideHiddenTests"
        se.__module__ = hh.__module__ = __name__
        return globals()[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "kernel":
        return launch(argv)
    p = probe()
    print(describe(p))
    print(json.dumps(asdict(p)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
