"""The Python binding of the urbandict C ABI, as bundled in the plugin zip.

The build copies plugin/python/urbandict.py and liburbandict.so.1 into libs/ side by side
(target qgis_plugin_zip), so the binding finds the library next to itself; nothing of the
binding is repeated here.
"""

from .libs import urbandict as ud  # noqa: F401
