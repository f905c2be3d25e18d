"""tests/astrometry: no network. astropy (a test dependency) must never download IERS data."""

try:
    from astropy.utils import iers as _astropy_iers
except ImportError:  # pragma: no cover (astropy is in the test extras)
    pass
else:
    _astropy_iers.conf.auto_download = False
    _astropy_iers.conf.auto_max_age = None
