"""MCAP run logs that replay in Foxglove (``docs/foxglove.md``).

:class:`McapRecorder` subscribes to the learner's events
(:mod:`learner.events`) and writes one ``.mcap`` file per run;
:func:`read_run` decodes it back, even when the run was killed. The learner
and the environments never import this package.
"""

from recording.reader import LoggedMessage, RunLog, read_run
from recording.recorder import McapRecorder

__all__ = ["LoggedMessage", "McapRecorder", "RunLog", "read_run"]
