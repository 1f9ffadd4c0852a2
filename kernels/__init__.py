"""Warp device code of rcfdem_warp (installed as ``rcfdem_warp.kernels``).

One module per pipeline stage; host drivers live in ``rcfdem_warp``. Always import as
``rcfdem_warp.kernels.<module>``, never as a top-level ``kernels`` package.
"""
