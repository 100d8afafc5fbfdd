"""Plug-in policies: any class with `reset(task)` and `act(observation) -> 5 floats`, from a module or a file.

`mgu eval --policy my_pkg.my_module:MyPolicy` (or `path/to/file.py:MyPolicy`) names the class;
`--policy-arg KEY=VALUE` are its constructor's keyword arguments; `--track` says what its
observations hold (`benchmarks.protocol.rules`). The agent spec keeps all three as JSON, so pool workers
rebuild the same policy. A plug-in that cannot be loaded is a `PluginError` (bad input, before any
rollout); one that fails during a rollout (raises, or returns an action that is not 5 finite floats)
is a `PolicyError`: that rollout is recorded as an error and the evaluation goes on.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib
import importlib.util
import inspect
import json
import os
import signal
import sys
import threading
import traceback
from pathlib import Path

import numpy as np

from benchmarks.protocol.agent_base import Agent, PolicyError
from benchmarks.protocol.rules import TRACKS, policy_observation
from kitchen_sim import constants as C
from mgu_policy.robot.hashing import file_sha256

PLUGIN_KIND = "policy"  # agent specs `policy:{"args": ..., "target": ..., "track": ...}`
INTERFACE = "reset(task) and act(observation) -> 5 floats (docs/benchmark_protocol.md)"
TARGET_FORM = "MODULE:CLASS or FILE.py:CLASS (e.g. examples/mean_replay.py:MeanReplay)"
ACTION_RULE = (f"return {len(C.ACTION_NAMES)} finite floats, shape ({len(C.ACTION_NAMES)},): "
               f"{', '.join(C.ACTION_NAMES[:-1])} (rad) and {C.ACTION_NAMES[-1]} (m)")


class PluginError(ValueError):
    """A plug-in policy that cannot be loaded or built; the message names the problem and the fix."""


def plugin_spec(target: str, args: dict, track: str) -> str:
    """The agent spec of the plug-in class `target` built with `args`, on `track`.

    Raises:
        PluginError: an unknown track, or `target` is not MODULE:CLASS or FILE.py:CLASS.
    """
    if track not in TRACKS:
        raise PluginError(f"unknown track {track!r}; valid tracks: {', '.join(TRACKS)}")
    _split_target(target)
    return f"{PLUGIN_KIND}:" + json.dumps({"target": target, "args": args, "track": track}, sort_keys=True,
                                          separators=(",", ":"))


def parse_spec(spec: str) -> dict:
    """`{"target", "args", "track"}` of a plug-in spec made by `plugin_spec`."""
    kind, _, body = spec.partition(":")
    try:
        parsed = json.loads(body) if kind == PLUGIN_KIND else None
    except json.JSONDecodeError:
        parsed = None
    if not isinstance(parsed, dict) or set(parsed) != {"target", "args", "track"}:
        raise PluginError(f"{spec!r} is not a plug-in agent spec; make one with `mgu eval --policy {TARGET_FORM}`")
    return parsed


def spec_label(spec: str) -> str:
    """A short name of agent `spec` for progress bars: a plug-in's CLASS (track), any other spec as is."""
    if not spec.startswith(PLUGIN_KIND + ":"):
        return spec
    parsed = parse_spec(spec)
    return f"{parsed['target'].rpartition(':')[2]} ({parsed['track']})"


def load_class(target: str) -> type:
    """The class `target` names (MODULE:CLASS, or FILE.py:CLASS loaded from that file).

    Raises:
        PluginError: the module or file cannot be found or loaded, or holds no such class.
    """
    where, name = _split_target(target)
    module = _load_file(Path(where)) if _is_file(where) else _import(where, name)
    cls = getattr(module, name, None)
    if cls is None:
        defined = sorted(n for n, v in vars(module).items() if isinstance(v, type) and v.__module__ == module.__name__)
        raise PluginError(f"{where} has no {name!r} (classes defined there: {', '.join(defined) or 'none'}); "
                          "fix the name after the ':'")
    if not isinstance(cls, type):
        raise PluginError(f"{target} is a {type(cls).__name__}, not a class; point --policy at a class with {INTERFACE}")
    return cls


def check_interface(cls: type, args: dict) -> None:
    """`cls` has `reset(task)` and `act(observation)`, and its constructor takes `args`.

    Raises:
        PluginError: a method is missing or takes other arguments, or the constructor does not
            take `args`.
    """
    for method, params in (("reset", ["task"]), ("act", ["observation"])):
        if not callable(getattr(cls, method, None)):
            raise PluginError(f"{cls.__name__} has no {method}() method; a plug-in policy defines {INTERFACE}")
        raw = inspect.getattr_static(cls, method)
        call = params if isinstance(raw, staticmethod | classmethod) else [None, *params]
        if not _binds(getattr(cls, method), *call):
            raise PluginError(f"{cls.__name__}.{method}{_plain(getattr(cls, method))} cannot be called as "
                              f"{method}({', '.join(params)}); a plug-in policy defines {INTERFACE}")
    if not _binds(cls, **args):
        raise PluginError(f"{cls.__name__}{_plain(cls)} cannot be built with the arguments "
                          f"{', '.join(args) or '(none)'}; give its arguments as --policy-arg KEY=VALUE")


class PluginAgent(Agent):
    """A plug-in policy, fed its track's observation (`benchmarks.protocol.rules.policy_observation`).

    Raises:
        PluginError: on construction, the class cannot be loaded, lacks the interface, or its
            constructor raised.
        PolicyError: in `begin` or `act`, the policy raised or returned a bad action (the step
            is named).
    """

    def __init__(self, spec: str):
        parsed = parse_spec(spec)
        self.track = parsed["track"]
        cls = load_class(parsed["target"])
        check_interface(cls, parsed["args"])
        try:
            self.policy = cls(**parsed["args"])
        except Exception as err:
            call = ", ".join(f"{k}={v!r}" for k, v in parsed["args"].items())
            raise PluginError(f"{cls.__name__}({call}) raised {_raised(err)}; fix the constructor or its "
                              "--policy-arg values") from err

    def begin(self, env) -> None:
        self.task, self.step = env.task.name, 0
        try:
            with bounded_call(f"reset({self.task!r})"):
                self.policy.reset(self.task)
        except (Exception, SystemExit) as err:
            raise PolicyError(f"reset({self.task!r}) raised {_raised(err)}; fix reset() there") from err

    def act(self, obs):
        step, self.step = self.step, self.step + 1
        if _STEP_SINK is not None:
            _STEP_SINK.value = step
        try:
            with bounded_call(f"step {step}: act()"):
                action = self.policy.act(policy_observation(obs, self.task, self.track))
        except StepTimeout as err:
            raise PolicyError(str(err)) from None
        except (Exception, SystemExit) as err:  # sys.exit() in act() ends this rollout, not the evaluation
            raise PolicyError(f"step {step}: act() raised {_raised(err)}; fix act() there") from err
        return checked_action(action, step)


_STEP_SINK = None  # a shared integer a supervising process reads when this one dies (report_steps_to)


def report_steps_to(value) -> None:
    """Write the step of every `act()` call into `value` (a `multiprocessing.Value("i")`), so that
    the process supervising this one can name the step at which it died."""
    global _STEP_SINK
    _STEP_SINK = value


STEP_TIMEOUT_ENV = "MGU_PLUGIN_STEP_TIMEOUT_S"  # `mgu eval --step-timeout` sets it for its worker processes
DEFAULT_STEP_TIMEOUT_S = 10.0  # a control step is 0.1 s of robot time; ten seconds of thinking is a hang


class StepTimeout(Exception):
    """A plug-in's reset() or act() ran past the per-step time limit."""


def step_timeout_s() -> float:
    """The per-call time limit of a plug-in (``MGU_PLUGIN_STEP_TIMEOUT_S``, default 10 s; 0: none)."""
    try:
        value = float(os.environ.get(STEP_TIMEOUT_ENV, DEFAULT_STEP_TIMEOUT_S))
    except ValueError:
        return DEFAULT_STEP_TIMEOUT_S
    return value if value >= 0 and np.isfinite(value) else DEFAULT_STEP_TIMEOUT_S


@contextlib.contextmanager
def bounded_call(what: str):
    """Run the block under the per-step time limit (SIGALRM, main thread only), with anything the
    plug-in prints sent to stderr: the command's own output on stdout stays the results'."""
    limit = step_timeout_s()
    timed = limit > 0 and threading.current_thread() is threading.main_thread() and hasattr(signal, "setitimer")

    def expire(signum, frame):
        raise StepTimeout(f"{what} ran past the {limit:g} s limit per step (`mgu eval --step-timeout`); "
                          "make it faster, or raise the limit")

    previous = signal.signal(signal.SIGALRM, expire) if timed else None
    if timed:
        signal.setitimer(signal.ITIMER_REAL, limit)
    real_exit, os._exit = os._exit, _refuse_exit  # os._exit() in a plug-in ends its rollout, not the process
    try:
        with contextlib.redirect_stdout(sys.stderr):
            yield
    finally:
        os._exit = real_exit
        if timed:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, previous)


class ProcessExit(Exception):
    """A plug-in called ``os._exit()``, which would have ended the evaluation's process."""


def _refuse_exit(status: int = 0) -> None:
    raise ProcessExit(f"os._exit({status}) (it would have ended the evaluation); return an action instead")


def checked_action(action, step: int) -> np.ndarray:
    """`action` as float32 (5,), or a PolicyError naming `step` and the rule it breaks."""
    try:
        values = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError):
        raise PolicyError(f"step {step}: act() returned {type(action).__name__} {str(action)[:60]!r}, not "
                          f"numbers; {ACTION_RULE}") from None
    if values.shape != (len(C.ACTION_NAMES),):
        raise PolicyError(f"step {step}: act() returned an action of shape {values.shape}; {ACTION_RULE}")
    if not np.isfinite(values).all() or (np.abs(values) > np.finfo(np.float32).max).any():
        raise PolicyError(f"step {step}: act() returned a non-finite action {values.tolist()} (in float32, "
                          f"the env's type); {ACTION_RULE}, never NaN, inf or beyond float32's range")
    return values.astype(np.float32)


def plugin_identity(spec: str) -> bytes:
    """What a plug-in is, for its fingerprint: the spec (class, arguments, track), the bytes of its
    source (for FILE.py, every module beside the file and in the packages there, which it may import;
    for a module, every file of its top-level package) and of every file or folder an argument names."""
    parsed = parse_spec(spec)
    digest = hashlib.sha256(spec.encode())
    where, _ = _split_target(parsed["target"])
    paths = _source_files(where) + [Path(v) for v in parsed["args"].values() if isinstance(v, str) and v]
    for path in paths:
        if path.is_dir() and _is_file(where) and path == Path(where).parent:
            files = _python_tree(path)  # a file plug-in's folder: its modules, not whatever else lies there
        elif path.is_dir():
            files = sorted(p for p in path.rglob("*") if p.is_file() and "__pycache__" not in p.parts)
        else:
            files = [path] if path.is_file() else []
        for f in files:
            digest.update(f"{f.relative_to(path) if f != path else f.name}:{file_sha256(f)}".encode())
    return digest.digest()


def _python_tree(folder: Path) -> list[Path]:
    """The ``.py`` files of ``folder`` and of the packages (folders with ``__init__.py``) under it."""
    files = sorted(folder.glob("*.py"))
    for sub in sorted(p for p in folder.iterdir() if p.is_dir() and (p / "__init__.py").is_file()
                      and not p.name.startswith(".")):
        files += _python_tree(sub)
    return files


def _split_target(target: str) -> tuple[str, str]:
    where, sep, name = target.rpartition(":")
    if not sep or not where or not name.isidentifier():
        raise PluginError(f"--policy takes {TARGET_FORM}, got {target!r}")
    return where, name


def _is_file(where: str) -> bool:
    return where.endswith(".py") or "/" in where or os.sep in where


def _load_file(path: Path):
    if not path.is_file():
        raise PluginError(f"no plug-in file {path} (the part before ':CLASS'); check the path")
    name = "mgu_plugin_" + hashlib.sha256(str(path.resolve()).encode()).hexdigest()[:12]
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # before running it, as `import` does (dataclasses look it up)
    try:
        spec.loader.exec_module(module)
    except Exception as err:
        del sys.modules[name]
        fix = "install what it needs into this venv" if isinstance(err, ModuleNotFoundError) else "fix the file"
        raise PluginError(f"loading {path} raised {_raised(err)}; {fix}") from err
    return module


def _import(where: str, name: str):
    try:
        return importlib.import_module(where)
    except ModuleNotFoundError as err:
        if err.name and (where == err.name or where.startswith(err.name + ".")):
            raise PluginError(f"cannot import {where} ({err}); install it into this venv, put its folder on "
                              f"PYTHONPATH, or name its file: path/to/{where.rpartition('.')[2]}.py:{name}") from err
        raise PluginError(f"importing {where} raised {_raised(err)}; install what it needs into this venv") from err
    except Exception as err:
        raise PluginError(f"importing {where} raised {_raised(err)}; fix the module") from err


def _source_files(where: str) -> list[Path]:
    if _is_file(where):  # the file's folder: a helper module beside it that it imports is part of it
        return [Path(where).parent]
    try:
        found = importlib.util.find_spec(where.partition(".")[0])
    except (ImportError, ValueError):
        found = None
    if found is None:
        return []
    return [Path(p) for p in found.submodule_search_locations or [found.origin] if p]


def _binds(fn, *args, **kwargs) -> bool:
    try:
        inspect.signature(fn).bind(*args, **kwargs)
    except TypeError:
        return False
    except ValueError:  # no signature to read (a builtin): let the call decide
        pass
    return True


def _plain(fn) -> inspect.Signature:
    """`fn`'s signature without its annotations: `(self, task)`, `(offset=0.0)`."""
    signature = inspect.signature(fn)
    empty = inspect.Parameter.empty
    return signature.replace(parameters=[p.replace(annotation=empty) for p in signature.parameters.values()],
                             return_annotation=empty)


def _raised(err: BaseException) -> str:
    """`Kind: message (at file:line)`, the line where it was raised."""
    frames = traceback.extract_tb(err.__traceback__)
    where = f" (at {Path(frames[-1].filename).name}:{frames[-1].lineno})" if frames else ""
    return f"{type(err).__name__}: {err}{where}"
