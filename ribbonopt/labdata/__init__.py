"""Realistic measurement records with a known truth, for tests, benchmarks and demos.

Not a stage: nothing in the stages imports it. :mod:`~ribbonopt.labdata.modal` makes the
physics (hammer tests, releases, ambient excitation of a modal system, modes that drift
with amplitude), :mod:`~ribbonopt.labdata.mess` what laboratories add to it (noise, mains
hum, DC steps, baseline drift, clipping), :mod:`~ribbonopt.labdata.hard` the records real
footbridges give that simple analyses get wrong (short drifting hammer tests, a shaker with a
free tail, one-channel ambient, strain gauges), and :mod:`~ribbonopt.labdata.files` writes the
result the way laboratories write files (CSV dialects, every LabVIEW .lvm layout, UFF 58,
TDMS).
"""

from ribbonopt.labdata.mess import Mess, add_mess
from ribbonopt.labdata.modal import ModalSystem, SyntheticRecord, ambient_record, hammer_record, system_from_problem

__all__ = ["ModalSystem", "SyntheticRecord", "hammer_record", "ambient_record", "system_from_problem", "Mess", "add_mess"]
