"""Contacts: point contacts and planar (multi-point) contacts with friction pyramids."""

from .base import Contact
from .planar_contact import PlanarContact, rectangle_corners
from .point_contact import PointContact

ContactSet = PlanarContact  # OCRA's name for several points of one segment

__all__ = ["Contact", "ContactSet", "PlanarContact", "PointContact", "rectangle_corners"]
