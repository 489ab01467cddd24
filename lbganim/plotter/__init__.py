"""Pen plotters: stipples as SVG strokes in millimetres, one Inkscape layer per pen
(:mod:`.svg`), visited in a short pen-up order (:mod:`.tour`)."""
from .svg import (ORDERS, PAGES, PITCH, Layout, PenLayer, Plot, PlotterParams, dot_stroke, fit,  # noqa: F401
                  parse_page, pen_order, plot)
