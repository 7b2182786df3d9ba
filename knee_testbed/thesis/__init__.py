"""The thesis's simulation chapters, reproduced: ``ch3`` (the describing-function position
controller on the camera pan system) and ``ch4`` (the controllers on the knee).

Each chapter's ``chapter.reproduce(out, ...)`` writes its folder; the command layer
(``knee_testbed.commands.thesis_ch3``/``thesis_ch4``) parses the options.
"""
