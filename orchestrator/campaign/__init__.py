"""Campaigns: many runs of one or more scenarios over a design of points, in parallel on Dask.

``run_campaign(path, out_dir)`` (see :mod:`uavcosim.campaign.engine`) is the library entry point;
``uavcosim campaign`` its command. The format is in ``docs/campaigns.md``.
"""
