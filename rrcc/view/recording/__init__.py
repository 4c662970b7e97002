"""Rerun recordings of training: what the robot did, decision by decision (issue 5), and their
review in a viewer of rrcc's own (issue 20).

This package is the only place that imports rerun (pinned: rerun-sdk 0.41.0; its
API changes between releases):

- ``writer``: the :class:`Recorder`, which writes one recording (an ``.rrd`` file,
  and/or a stream to a viewer);
- ``shapes``: the model's geoms as rerun archetypes;
- ``layout``: the viewer's blueprints (a seed's recording, the curves recording);
- ``reader``: recordings read back (:func:`read_recording`, :func:`read_curves`);
- ``curves``: the learning curves of all of a run's seeds as one recording;
- ``viewer``: rerun's native and web viewers on ports of rrcc's own;
- ``serve``: recordings over HTTP with CORS, for a viewer elsewhere;
- ``screenshot``: the web viewer in headless Chromium, pictured once loaded;
- ``review``: ``rrcc review``'s four ways of opening runs (:func:`review`).

A Recorder can hold several seeds (entity paths start with ``seed_<n>``);
``rrcc.runs.train`` writes one file per seed, each its own recording with its own
application id (so that the viewer keeps a blueprint per recording, naming only its
seed), and ``review`` opens them together. Give Recorders the same ``recording_id``
to have the viewer merge their files into one recording (a resumed seed's segments).

Entity layout::

    scene/walls/<geom>, scene/obstacles/<geom>   static: the task's obstacle geoms, real shapes
    scene/fixed/<geom>                           static: other fixed geoms (e.g. the arm's base)
    scene/goal                                   static: the TaskSpec's goal box
    seed_<n>/<track>/robot/<geom>                each robot geom: its shape, then one
                                                 Transform3D per logged physics step
    seed_<n>/<track>/qpos                        full qpos per logged physics step (Scalars, named by
                                                 joint; on ``sim_time`` only)
    seed_<n>/<track>/trail/d<k>                  decision k of the current episode: the robot
                                                 at its decision point (dark) and the path of
                                                 the reaching point during it (LineStrips3D)
    seed_<n>/<track>/decisions                   per decision (at its start): episode,
                                                 step_in_episode, decision, steps, outcome, greedy
    seed_<n>/<track>/scalars/{q,td,outcome,steps}  per decision (at its end); the line series
                                                 (qpos, q, td) are cleared before an episode that
                                                 does not follow the last one logged: a gap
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
- ``decision`` (sequence): the caller's decision counter. A greedy evaluation's decisions
  come one after another after the last training decision seen for its seed.
- ``episode`` (sequence): the caller's episode number; a greedy evaluation is the next
  episode after the last training episode seen (the caller's numbers stay in ``decisions``).

The properties (``/__properties/rrcc``) hold no absolute path: the task and model files
relative to the run folder (``bundled:NAME`` for rrcc's own), the run folder relative to the
recording's folder.
"""

from rrcc.view.recording.layout import TRACKS, blueprint, curves_blueprint
from rrcc.view.recording.reader import Column, RecordedPath, Recording, RecordingError, read_curves, read_recording
from rrcc.view.recording.review import MODES, Run, review
from rrcc.view.recording.viewer import ViewerError, grpc_url, no_display, own_viewer
from rrcc.view.recording.writer import Recorder

__all__ = [
    "MODES",
    "TRACKS",
    "Column",
    "RecordedPath",
    "Recorder",
    "Recording",
    "RecordingError",
    "Run",
    "ViewerError",
    "blueprint",
    "curves_blueprint",
    "grpc_url",
    "no_display",
    "own_viewer",
    "read_curves",
    "read_recording",
    "review",
]
