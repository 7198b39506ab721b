"""auv-formation-env: formation control of AUV groups over slow, lossy, delayed acoustic links.

Layers (each imports only those beneath it): ``dynamics`` (vehicle models and the integrator),
then communication, task, environment and evaluation as they land. Importing the package imports
neither matplotlib nor any plotting code.
"""

__version__ = "0.1.0"
