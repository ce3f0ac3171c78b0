"""Frame pipeline of the VLP platform: find nodes in a camera frame, read their
rolling-shutter fingerprints, tell which node is which and locate the camera.

The library is plain Python (NumPy, OpenCV, SciPy); the Django app around it only
adds management commands. Start at :func:`detection.pipeline.process_frame`.
"""
