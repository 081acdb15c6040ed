"""``python -m fsi.config > docs/case-format.md``: the case-file reference, generated from
the schema (:func:`fsi.config.schema.markdown` of :class:`fsi.config.case.Case`)."""

import sys

from fsi.config.case import Case
from fsi.config.schema import markdown

sys.stdout.write(markdown(Case))
