"""Pictures and pages: sweep plots, path plots, contact sheets, the HTML report."""
