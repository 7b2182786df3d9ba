"""Thesis chapter 3 (Hu 2005, sec. 3.3-3.4) on the camera_pan model.

``cases`` (the laws and the four step runs), ``loops`` (the loops the backlash sees and
their describing-function analysis), ``study`` (the compensator over a grid), ``figures``
and ``study_figure``, ``findings`` (claims against numbers), ``chapter`` (the output folder).
"""
