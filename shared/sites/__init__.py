"""Sites: a map with its points of interest, a sample specification and sample tasks."""

from shared.sites.site import Site, tasks_between

__all__ = ["Site", "tasks_between"]
