"""hmcvt_plant package."""
