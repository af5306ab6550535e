"""The optimisers of DMP weights behind one interface (``PolicyOptimizer``: ask, tell, mean,
history, options; ``step`` where the cost is built in), made by name (``make_optimizer``).

Registered: the paper's four algorithms (``_pi2``: PI^2, PI^2-CMA, PI^2-KCCA, PI^2-CMA-KCCA, the
C++ core), pycma's CMA-ES and separable CMA-ES as baselines (``_pycma``), and error-informed
refinement (``_refine``, a method of this library's own, issue 26). A new optimiser is
one file here that registers itself, plus its import below.
"""

from pi2kcca.optimizers._interface import (
    OptimizerInfo,
    PolicyOptimizer,
    make_optimizer,
    optimizer_info,
    optimizer_names,
    register,
)
from pi2kcca.optimizers._pi2 import (
    Pi2Optimizer,
    check_options,
    config_to_dict,
    core_optimizer,
    core_options,
    option_help,
    optimizer_option_defaults,
    outer_loop_reading,
    paper_update,
    rollouts_per_iteration,
    update_reading,
)
from pi2kcca.optimizers._pycma import (
    BASELINE_OPTIONS,
    BASELINE_POPULATION,
    BASELINES,
    PycmaOptimizer,
    baseline_settings,
    import_cma,
)
from pi2kcca.optimizers._refine import REFINE_DEFAULTS, REFINE_OPTIONS, RefineOptimizer

__all__ = [
    "BASELINES",
    "BASELINE_OPTIONS",
    "BASELINE_POPULATION",
    "OptimizerInfo",
    "Pi2Optimizer",
    "PolicyOptimizer",
    "PycmaOptimizer",
    "REFINE_DEFAULTS",
    "REFINE_OPTIONS",
    "RefineOptimizer",
    "baseline_settings",
    "check_options",
    "config_to_dict",
    "core_optimizer",
    "core_options",
    "import_cma",
    "make_optimizer",
    "option_help",
    "optimizer_info",
    "optimizer_names",
    "optimizer_option_defaults",
    "outer_loop_reading",
    "paper_update",
    "register",
    "rollouts_per_iteration",
    "update_reading",
]
