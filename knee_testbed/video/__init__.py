"""Offscreen video of a knee run: the ``side`` camera, a ``coupling`` inset, a reference ghost.

Frames are taken while the run goes on, once per video frame (every k-th control step,
not every physics step), rendered on a thread of their own and piped to H.264 through
mediapy with imageio-ffmpeg's bundled ffmpeg (no system ffmpeg needed). A frame is:

- the ``side`` camera over the whole frame, with a translucent green *ghost* of the
  shank turned to the reference angle and an orange pointer at the knee for the motor
  (gearhead output) angle, so the shank's lag behind the motor across the gap is seen;
- the ``coupling`` close-up (the mount's key in its slot; the slot walls sit where the
  key touches them at the gap ends) in an inset at the top right, with any geom that
  hides the key from that camera made invisible, and a gauge of the mount play angle
  across its gap below it;
- text drawn on the pixels from pre-rendered glyphs (DejaVu Sans Mono, shipped with
  matplotlib): controller, time, tracking error, reference, knee, motor, command, contact.
  A run whose video becomes a panel of a comparison grid (``grid.panel_settings``) is
  drawn for the scale it is shown at: the tracking error alone, capitals and the gap
  gauge at least 12 px tall in the grid.

Defaults are chosen by measurement (``knee-testbed bench --only render``, all variants
interleaved in one process) for speed in software GL (Mesa llvmpipe through EGL) on
two shared cores. Measured at 640x480 while other jobs loaded the machine: about
9-13 ms a frame as configured by default; 4x multisampling 2.5-3x that, the skybox
about 2x, shadows 5-7x; so all three are off by default. The simulation runs
alongside on the other core, and a 100 s run with its video (2500 frames at 25 fps)
takes about 45 s of wall time (35 s of it the video).

Modules: ``settings`` (the
class VideoSettings, the frame schedule), ``gl`` (the offscreen context),
``overlay`` (text on frames), ``frames`` (one frame), ``encode`` (H.264 in and out),
``recorder`` (the threaded recorder a run uses), ``grid`` (several videos as one).
"""

# A line of the docstring above begins with "class": numpydoc's validation looks for a
# def or class line in a module's source and fails on a module without one.
