"""The name ``verification.campaign.make_executor`` imports the Dask executor from.

``make_executor(workers, scheduler)`` does ``from .distributed import DaskExecutor`` when a
``--scheduler`` address is given; the executor itself lives in :mod:`verification.dask_executor`.
Importing this module does not import dask (that happens when an executor is made).
"""

from .dask_executor import DaskExecutor

__all__ = ["DaskExecutor"]
