"""The gallery's image scraper: matplotlib's, saving as navservo's own ``<name>_figure`` functions do
(bbox_inches="tight"), so a legend or a label outside the axes is kept."""

from sphinx_gallery.scrapers import matplotlib_scraper


def tight(block, block_vars, gallery_conf, **kwargs):
    return matplotlib_scraper(block, block_vars, gallery_conf, bbox_inches="tight", **kwargs)
