"""Opening a recording: the rerun CLI, the web viewer, screenshots.

`viewer` (`viewer_command`, `verify_recording`), `web_viewer` (served on
localhost, ``offboard view --web``), `render` (the native viewer under
Xvfb), `browser_check` (the web viewer in headless Chromium).
"""
