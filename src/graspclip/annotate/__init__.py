"""graspclip.annotate: a browser tool to draw, adjust and task-label grasps of an imported dataset.

    graspclip annotate data/cornell --port 8765

See :mod:`.app` (HTTP API and page) and :mod:`.session` (the validated, committed edits).
"""
