"""nbgrader settings for a student's Validate button (found through JUPYTER_CONFIG_PATH).

Students validate their copies in work/, where the course's nbgrader_config.py is not: without a
file here nbgrader would warn "No nbgrader_config.py file found" in the server log on every Validate.
The per-cell limit is the course's (nbgrader_config.py), so Validate stops an endless loop as grading does.
"""
c = get_config()  # noqa: F821 (provided by traitlets when it loads this file)

c.Execute.timeout = 60
c.Execute.interrupt_on_timeout = True
