"""What the sub-commands read from their arguments: the configuration (with the solver options
applied), the fault to replan and the warm start."""

from __future__ import annotations

from ..core.config.params import Config, load_config
from ..core.errors import InputError


def config_from_args(args) -> Config:
    """The configuration of ``--config``, with ``--max-iterations``, ``--time-budget`` and
    ``--linearisation`` applied where the sub-command has them."""
    cfg = load_config(args.config)
    changes = {}
    if getattr(args, "max_iterations", None) is not None:
        changes["max_iterations"] = args.max_iterations
    if getattr(args, "time_budget", None) is not None:
        changes["time_budget"] = args.time_budget
    if getattr(args, "linearisation", None):
        changes["linearisation"] = args.linearisation
    return cfg.with_solver(**changes) if changes else cfg


def fault_from_args(cfg: Config, args):
    """The fault of exactly one of ``--case``, ``--t-fail``/``--eta`` and ``--state-file``."""
    from ..core.planning.inputs import fault_from_case, fault_from_file, fault_from_nominal

    chosen = [args.case is not None, args.t_fail is not None or args.eta is not None, args.state_file is not None]
    if sum(chosen) != 1:
        raise InputError("give exactly one of --case, --t-fail/--eta, --state-file")
    if args.case is not None:
        return fault_from_case(cfg, args.case)
    if args.state_file is not None:
        return fault_from_file(cfg, args.state_file)
    if args.t_fail is None or args.eta is None:
        raise InputError("--t-fail and --eta go together")
    return fault_from_nominal(cfg, args.t_fail, args.eta)


def warm_start_from_args(args):
    """The warm start of ``--warm-start`` (``--model``/``--neighbours`` override the shipped
    files), or None for the cold start; its fallback warnings go to stderr as one line each."""
    import logging

    from ..core.planning.warmstart import make_warm_start

    logging.basicConfig(format="mav-replan: warning: %(message)s", level=logging.WARNING)
    return make_warm_start(args.warm_start, args.model, args.neighbours)
