"""Each stage as a function from a loaded problem (and the artefacts it needs) to its
typed result, with the files it writes under ``results/<problem>/``.

The CLI commands and ``study`` both call these; nothing chains stages through a command
line. A function here computes, writes atomically and returns; it never prints.
"""
