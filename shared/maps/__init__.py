"""Occupancy-grid maps, their importers (ROS map_server, MovingAI) and the warehouse generator."""

from shared.maps.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid, PointOfInterest

__all__ = ["FREE", "OCCUPIED", "UNKNOWN", "OccupancyGrid", "PointOfInterest"]
