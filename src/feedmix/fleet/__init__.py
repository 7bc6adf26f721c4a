"""Field evidence from a fleet of mixer wagons: measured duty cycles, the joint wear-law fit, the answer.

Modules: :mod:`~feedmix.fleet.tables` (the CSV readers), :mod:`~feedmix.fleet.duty`
(a machine's fused logs into a measured duty cycle), :mod:`~feedmix.fleet.wearfit`
(k_a and the background wear fitted jointly on tread readings),
:mod:`~feedmix.fleet.answer` (lives, remaining lives, the retrofit gain),
:mod:`~feedmix.fleet.assess` (the orchestrator, :func:`assess_fleet`) and
:mod:`~feedmix.fleet.synthetic` (the synthetic fleet twin).  docs/fleet.md
describes the data a user brings and what feedmix makes of it.
"""

from .assess import FleetResult, assess_fleet

__all__ = ["FleetResult", "assess_fleet"]
