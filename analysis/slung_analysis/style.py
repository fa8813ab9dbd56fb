"""Sizes of every figure the tool writes, for print: a figure is at most WIDTH
inches wide (a paper's text width) and no font is below 8 pt at that size, so a
figure printed or pasted at its own width keeps its text readable. The PNG's dpi
is only its pixel density (the report's HTML prints each figure at its own
width). Used by the report's figures and by plot_run.py."""
WIDTH = 7.0       # inches
MAX_HEIGHT = 9.0  # inches: a figure fits one page with its caption
MIN_PT = 8
STYLE = {"font.size": 9, "axes.titlesize": 10, "axes.labelsize": 9, "xtick.labelsize": 8,
         "ytick.labelsize": 8, "legend.fontsize": 8, "figure.titlesize": 10,
         "legend.title_fontsize": 8}
DIMENSIONLESS = "dimensionless"  # the unit text of an axis without a unit
CATEGORIES = "slung_categories"  # attribute of a matplotlib axis whose ticks are names, not numbers


def with_unit(label, unit):
    """An axis label ending in its unit: "name (unit)", "(dimensionless)" when it has none."""
    return "%s (%s)" % (label, unit if unit and unit not in ("1", "-") else DIMENSIONLESS)
