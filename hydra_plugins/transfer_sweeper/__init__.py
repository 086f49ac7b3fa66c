"""Hydra plugins of gvf-transfer (``hydra_plugins`` is Hydra's namespace for them: it instantiates a sweeper only
from there).  :mod:`.covering`: ``hydra/sweeper=covering``, the basic sweeper that checks a covering set of a
batch's jobs before launching it instead of every job."""
