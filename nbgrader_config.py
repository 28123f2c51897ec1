"""nbgrader configuration of the mcsensors course (nbgrader 0.9, JupyterLab 4).

Run every nbgrader command from this folder (the course root): elsewhere
nbgrader silently creates an empty gradebook and ignores this file. The make
targets (`make exercises`, `make autograde`, `make feedback`) do that for you.
"""
import os

c = get_config()  # noqa: F821 (provided by traitlets when it loads this file)

here = os.path.dirname(os.path.abspath(__file__))

c.CourseDirectory.course_id = "mcsensors"
c.CourseDirectory.root = here
# Source notebooks with solutions and hidden tests live in solutions/<assignment>/;
# the student release that nbgrader generates from them is committed in exercises/<assignment>/.
c.CourseDirectory.source_directory = "solutions"
c.CourseDirectory.release_directory = "exercises"
c.CourseDirectory.submitted_directory = "submitted"
c.CourseDirectory.autograded_directory = "autograded"
c.CourseDirectory.feedback_directory = "feedback"
c.CourseDirectory.db_url = "sqlite:///" + os.path.join(here, "gradebook.db")
# Only notebooks are assignment files; data come from the installed package.
c.CourseDirectory.ignore = [".ipynb_checkpoints", "*.pyc", "__pycache__", "feedback", "checks.py"]

# Per-cell time limit while autograding or validating, in seconds. Graded cells are
# written to finish in a few seconds; an endless loop is interrupted after this.
c.Execute.timeout = 60
c.Execute.interrupt_on_timeout = True
# A student who deletes a graded or test cell gets it back (and its points at stake),
# instead of the notebook being flagged for manual grading.
c.OverwriteCells.add_missing_cells = True
# Keep runaway output (print in a loop) from bloating the autograded notebooks.
c.LimitOutput.max_lines = 1000
c.LimitOutput.max_traceback = 100

# What students see in place of a solution.
c.ClearSolutions.code_stub = {"python": "# YOUR CODE HERE\nraise NotImplementedError()"}
c.ClearSolutions.text_stub = "YOUR ANSWER HERE"

# Autograding runs each notebook in the sandbox of mcsensors_instructor.sandbox (CPU, memory and
# write limits, a clean kernel per notebook); the rest of the list is nbgrader's default.
c.Autograde.autograde_preprocessors = [
    "mcsensors_instructor.sandbox.SandboxedExecute",
    "nbgrader.preprocessors.IgnorePattern",
    "nbconvert.preprocessors.ClearMetadataPreprocessor",
    "nbgrader.preprocessors.LimitOutput",
    "nbgrader.preprocessors.SaveAutoGrades",
    "nbgrader.preprocessors.AssignLatePenalties",
    "nbgrader.preprocessors.CheckCellMetadata",
]
# Hidden checks draw their inputs from this term's secret, which lives outside every repository
# (`make secret` creates it; MCSENSORS_SECRET overrides the file). Grading refuses to start without it.
c.SandboxedExecute.secret_file = os.environ.get("MCSENSORS_SECRET_FILE", "~/.config/mcsensors/course-secret")
# Feedback shows which tests failed and why, but never the code of hidden tests.
c.GenerateFeedback.preprocessors = [
    "nbgrader.preprocessors.GetGrades",
    "mcsensors_instructor.sandbox.HideHiddenTests",
    "nbconvert.preprocessors.CSSHTMLHeaderPreprocessor",
]
