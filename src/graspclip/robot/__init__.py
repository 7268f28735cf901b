"""graspclip.robot"""
