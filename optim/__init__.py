"""Design optimisation through the gearjax solver: declarative design variables
(:mod:`optim.variables`), smooth dynamic and quasi-static objectives and robust statistics
(:mod:`optim.objectives`), problems with exact gradients (:mod:`optim.problem`), the optax loop,
multi-start and saved results (:mod:`optim.loop`), projected Newton in the bounds
(:mod:`optim.newton`), problems from specs (:mod:`optim.specs`)."""

from .loop import OptimisationRun, multistart, optimise, reproduce
from .newton import box_newton, projected_newton
from .problem import PinErrors, Problem
from .variables import OptimisationInputError, Variable

__all__ = ["Variable", "OptimisationInputError", "Problem", "PinErrors", "optimise", "multistart",
           "reproduce", "OptimisationRun", "box_newton", "projected_newton"]
