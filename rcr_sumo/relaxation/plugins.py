"""A relaxation policy of the user's own: ``[relaxation] method = "package.module:Class"``.

The protocol. ``Class`` is any class (no base class needed) with:

- ``Class(config)``: built once per episode, given the episode's
  :class:`~rcr_sumo.relaxation.config.RelaxationConfig` (its ``seed`` for a seeded choice,
  its ``threshold_m``, ...);
- ``choose(context, candidates) -> Candidate | None``: called when the trigger fires (Eq. 2,
  or the budget trigger) and at least one candidate is left. ``context`` is the
  :class:`~rcr_sumo.planning.task_policy.PlanContext` of the plan just made (the task, the
  task plan, the grid path or None, the agent's and the goal's position, the time, the
  metres walked, the agent's region map in ``context.transition_system``); ``candidates``
  is a tuple of :class:`~rcr_sumo.relaxation.scores.Candidate` (``region``, ``label``,
  ``centre_xy_m``): the constrained regions on the frontier of what the agent can reach, not
  relaxed yet. Return one of them to relax it, or None to relax nothing now (the trigger is
  asked again after the next plan); any other answer is a PlanningError;
- optionally ``initial_task(original, classes) -> Formula``: the task the episode starts
  with (``classes``: the constrained classes of the original task); without it, the original.

What the built-in methods share is done for it: the trigger, the frontier, the rewrite of the
task (the chosen region allowed, the rest of its class still forbidden), the bound
``max_relaxations`` and the decision in the log (``method`` is the ``"package.module:Class"``
text). The module must be importable where the episode runs: installed, or on ``PYTHONPATH``
(a worker process starts with the caller's ``sys.path``). Example:
``docs/examples/nearest_crosswalk_policy.py``.
"""

from __future__ import annotations

import importlib
import inspect
from typing import TYPE_CHECKING, Any

from rcr_sumo.errors import ConfigError, PlanningError
from rcr_sumo.relaxation.methods import METHOD_CLASSES, RelaxationMethod

if TYPE_CHECKING:
    from rcr_sumo.ltl import Formula
    from rcr_sumo.planning.task_policy import PlanContext
    from rcr_sumo.relaxation.config import RelaxationConfig
    from rcr_sumo.relaxation.policies import RelaxationPolicy

OWNER = "RelaxationConfig"  # the setting a bad name is reported under: relaxation.method


def is_plugin_name(method: str) -> bool:
    """Whether ``method`` names a class of the user's (``module:Class``), not a built-in."""
    return isinstance(method, str) and method not in METHOD_CLASSES and ":" in method


def method_class(method: str) -> type[RelaxationMethod]:
    """The class that runs ``method``: a built-in one, or :class:`PluginMethod`."""
    return PluginMethod if is_plugin_name(method) else METHOD_CLASSES[method]


def _refuse(method: str, why: str) -> ConfigError:
    return ConfigError(OWNER, "method", method, f"'package.module:Class' of a policy class: {why}")


def load_policy_class(method: str) -> type:
    """The user's class named ``"package.module:Class"``, checked against the protocol;
    every way it can fail is one :class:`~rcr_sumo.errors.ConfigError` line."""
    module_name, _, class_name = method.partition(":")
    if not module_name or not class_name or ":" in class_name:
        raise _refuse(method, "one module, one colon, one class name")
    try:
        module = importlib.import_module(module_name)
    except Exception as error:  # noqa: BLE001 - any failure of the user's module is theirs
        why = f"module {module_name!r} does not import ({_one_line(error)})"
        raise _refuse(method, why) from None
    policy = getattr(module, class_name, None)
    if policy is None:
        raise _refuse(method, f"module {module_name!r} has no {class_name!r}")
    if not inspect.isclass(policy):
        raise _refuse(method, f"{class_name!r} is a {type(policy).__name__}, not a class")
    if not callable(getattr(policy, "choose", None)):
        raise _refuse(method, f"{class_name!r} has no choose(context, candidates) method")
    initial_task = getattr(policy, "initial_task", None)
    if initial_task is not None and not callable(initial_task):
        raise _refuse(method, f"{class_name!r}.initial_task is not a method")
    try:
        inspect.signature(policy).bind(None)
    except TypeError:
        raise _refuse(method, f"{class_name!r} must be built as {class_name}(config)") from None
    except ValueError:
        pass  # no signature to read (a builtin): it is tried when built
    return policy


def _one_line(error: BaseException) -> str:
    text = " ".join(str(error).split())
    return f"{type(error).__name__}: {text}" if text else type(error).__name__


class PluginMethod(RelaxationMethod):
    """Runs a user's policy class (the protocol is the module docstring's)."""

    def __init__(self, method: str, policy: Any):
        self.method, self.policy = method, policy

    @classmethod
    def for_config(cls, config: RelaxationConfig) -> RelaxationMethod:
        return cls(config.method, load_policy_class(config.method)(config))

    def initial_task(self, original: Formula, classes: tuple[str, ...]) -> Formula:
        initial_task = getattr(self.policy, "initial_task", None)
        return original if initial_task is None else initial_task(original, classes)

    def revise(self, policy: RelaxationPolicy, context: PlanContext) -> Formula | None:
        return policy.relax_if_triggered(context, self.choose)

    def choose(self, policy: RelaxationPolicy, context: PlanContext, rows, d_robot_m: float):
        candidates = tuple(policy.candidate(int(row)) for row in rows)
        chosen = self.policy.choose(context, candidates)
        if chosen is not None and chosen not in candidates:
            raise PlanningError(
                f"relaxation method {self.method!r}: choose() returned {chosen!r}, "
                "which is none of the candidates it was given (nor None)"
            )
        return chosen, []  # the log lists the chosen one alone: no scores were made
