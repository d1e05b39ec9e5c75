"""The run report: one self-contained HTML page per run, and index pages for regress and sweep.

``run_page`` gathers what a page shows of a run (header, verdict rows, events) and ``figures``
its plots as Plotly figure specs over decimated columns (``series``); ``render`` fills the Jinja2
templates with them and the inline plotly.js bundle (no network: scripts, styles and data in the
one file); ``index`` makes the regress and sweep pages; ``browser`` opens a page in headless
Chromium over the DevTools pipe (console errors, requests, timings, screenshots).
"""
