"""reglab's labs, one module each beside one MJCF file in ``assets/mjcf/``: ``reglab.labs.<name>``.

Installed, this folder is the package ``reglab.labs``; run a lab with :func:`reglab.run`.
"""

if __name__ != "reglab.labs":
    # An editable install puts the checkout on sys.path (for editors); the folder is not a package of its own.
    raise ImportError(f"this folder is the package reglab.labs: `import reglab.labs`, not `import {__name__}`")

#: The sections every page of reglab's own labs has: the plant, the scenarios and spec, and where reglab
#: follows the thesis and where it does not.
THESIS_PAGE_SECTIONS = ("## The plant", "## Scenarios and spec", "## The thesis and reglab")
