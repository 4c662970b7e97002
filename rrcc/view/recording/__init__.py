"""Rerun recordings of training: what the robot did, decision by decision (issue 5).

This package is the only place that imports rerun (pinned: rerun-sdk 0.41.0; its
API changes between releases):

- ``writer``: the :class:`Recorder`, which writes one recording (an ``.rrd`` file,
  and/or a spawned viewer);
- ``shapes``: the model's geoms as rerun archetypes;
- ``layout``: the viewer's default blueprint;
- ``reader``: recordings read back (:func:`read_recording`);
- ``viewer``: starting rerun's viewer (:func:`review`, :func:`viewer_command`).

A Recorder can hold several seeds (entity paths start with ``seed_<n>``);
``rrcc.runs.train`` writes one file per seed, each its own recording, and
``review`` opens them side by side. Give Recorders the same ``recording_id``
to have the viewer merge their files into one recording.

Entity layout::

    scene/walls/<geom>, scene/obstacles/<geom>   static: the task's obstacle geoms, real shapes
    scene/fixed/<geom>                           static: other fixed geoms (e.g. the arm's base)
    scene/goal                                   static: the TaskSpec's goal box
    seed_<n>/<track>/robot/<geom>                each robot geom: its shape, then one
                                                 Transform3D per logged physics step
    seed_<n>/<track>/qpos                        full qpos per logged physics step (Scalars)
    seed_<n>/<track>/trail/d<k>                  decision k of the current episode: the robot
                                                 at its decision point (dark) and the path of
                                                 the reaching point during it (LineStrips3D)
    seed_<n>/<track>/decisions                   per decision (at its start): episode,
                                                 step_in_episode, decision, steps, outcome, greedy
    seed_<n>/<track>/scalars/{q,td,outcome,steps}  per decision (at its end)
    seed_<n>/<track>/log                         one line of text per decision
    curves/seed_<n>/{reward_100,episode_length}  learning curves (``decision`` timeline only)

The scene's parts are those of ``rrcc.view.geometry.fixed_scene``, sorted from the
TaskSpec. ``<track>`` is ``train`` for training episodes and ``greedy`` for
greedy evaluations, so an evaluation never overwrites the training robot.

Timelines:

- ``sim_time`` (duration): the seed's physics steps × the model's timestep. Two
  instants that are not physics steps also take one step each, so that latest-at
  queries show them: the reset before an episode's first decision, and the put-back
  after a collision (the contact pose stays visible for one step). Decisions of
  episodes that are not logged still advance the clock when ``log_decision`` is
  called for them, so call it for every decision to keep ``sim_time`` the run's
  clock (it filters by itself); calling it only for wanted episodes also works, and
  then ``sim_time`` counts only the logged steps.
- ``decision`` (sequence): the caller's decision counter. A greedy evaluation is
  placed at the last training decision seen for its seed (it happened after it).
- ``episode`` (sequence): the caller's episode number (greedy evaluations: as given).
"""

from rrcc.view.recording.layout import TRACKS, blueprint
from rrcc.view.recording.reader import Column, RecordedPath, Recording, read_recording
from rrcc.view.recording.viewer import review, viewer_command
from rrcc.view.recording.writer import Recorder

__all__ = [
    "TRACKS",
    "Column",
    "RecordedPath",
    "Recorder",
    "Recording",
    "blueprint",
    "read_recording",
    "review",
    "viewer_command",
]
