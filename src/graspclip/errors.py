"""Errors that carry a message meant for the user (the CLI prints them as one line)."""


class GraspclipError(Exception):
    """A problem with the user's input, files or configuration, stated so they can fix it."""


class DataError(GraspclipError):
    """A dataset file is missing, corrupt or not in graspclip's format (the message names it)."""
