"""graspclip.serve"""
