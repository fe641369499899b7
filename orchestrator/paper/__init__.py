"""The paper's reproduction (``uavcosim report``): its experiments, figures and claims.

Depends on the general package (results, errors), never the reverse: nothing outside this
subpackage but the ``report`` command imports it.
"""
