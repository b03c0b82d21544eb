"""The PEP 517 backend of this package: setuptools' own, found offline.

pip builds in an isolated environment and would download the backend named
in ``requires``; there is no index to download from on a bench that is not
on the internet. So ``requires`` is empty and this shim hands every hook to
the setuptools that is already installed: the interpreter's own, else
Debian's python3-setuptools and python3-wheel
(/usr/lib/python3/dist-packages).
"""

import sys

try:
    import setuptools  # noqa: F401
except ImportError:
    sys.path.append("/usr/lib/python3/dist-packages")
    try:
        import setuptools  # noqa: F401
    except ImportError as e:
        raise ImportError("building hilsim needs setuptools: apt-get install python3-setuptools") from e

from setuptools.build_meta import *  # noqa: E402,F401,F403


def _none_if_present(hook):
    """setuptools asks for `wheel` to be installed into the build
    environment; Debian's python3-wheel already is, beside setuptools."""

    def ask(config_settings=None):
        try:
            import wheel  # noqa: F401
        except ImportError:
            return hook(config_settings)
        return []

    return ask


get_requires_for_build_wheel = _none_if_present(get_requires_for_build_wheel)  # noqa: F405
get_requires_for_build_editable = _none_if_present(get_requires_for_build_editable)  # noqa: F405
