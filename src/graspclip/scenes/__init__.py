"""graspclip.scenes"""
