"""Instructors' tooling for the mcsensors course: grading, hidden checks, sandbox, test classes.

Not in the students' edition (``tools/student_edition.py`` leaves this package out), and never
importable in a grading kernel: the kernel reads a copy of ``mcsensors`` only. Modules:

* :mod:`mcsensors_instructor.course`: autograde, feedback, report, dry run and release
  (``python -m mcsensors_instructor.course``; the Makefile's targets call it);
* :mod:`mcsensors_instructor.sandbox`: the sandbox every grading kernel runs in, and nbgrader's
  preprocessors that use it (``python -m mcsensors_instructor.sandbox`` reports what this machine supports);
* :mod:`mcsensors_instructor.verdicts`: hidden checks decided in the grader, the course secret
  (``python -m mcsensors_instructor.verdicts new``) and the library copy without the answers;
* :mod:`mcsensors_instructor.codeflags`: what an answer's syntax tree does that deserves a look;
* :mod:`mcsensors_instructor.classgen`: a class of made-up submissions, for the dry run and the tests.

The students' side of grading stays in :mod:`mcsensors.grading` (test-cell helpers) and
:mod:`mcsensors.check` (the check button). Nothing is imported eagerly.
"""
