"""Baselines the paper compares CA-DQN with: the coalition-formation approach
(Manathara, Sujit, Beard 2011), modified for sequential execution. Unlike CA-DQN, it
communicates: its messages are counted."""

from cadqn_sb3.baselines.coalition import CoalitionPlanner
from cadqn_sb3.baselines.formation import Respondent, form_coalition

__all__ = ["CoalitionPlanner", "Respondent", "form_coalition"]
