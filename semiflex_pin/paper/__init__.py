"""The paper's layer: closed forms, the equation audit, the reference rig, the experiment.

Jweeg & Al-Khafaji, *Kinematic Analysis of Semi-Flexible Robot* (2012): its closed-form
equations (:mod:`.closed_forms`) and their symbolic audit (:mod:`.audit`), the reference rig
and its data files (:mod:`.rig`), the raw gauge readings (:mod:`.readings`), synthetic ones
(:mod:`.gauges`) and the deflection measured from them (:mod:`.measured`), the reproduced
experiment (:mod:`.experiment`), and the error budget of the tip position over
its sweep (:mod:`.budget`).
"""
