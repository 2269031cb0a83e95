"""The paper's study: its humanoid (:mod:`.humanoid`), the arm-workspace experiment (:mod:`.workspace`,
:mod:`.results`) and its figures (:mod:`.figures`, matplotlib).

``from elcaps.paper import paper_workspace`` is the entry point of the case study (Section IV).
"""

from .results import BodyWorkspace, WorkspaceResult
from .workspace import arm_workspace, paper_workspace

__all__ = ["BodyWorkspace", "WorkspaceResult", "arm_workspace", "paper_workspace"]
