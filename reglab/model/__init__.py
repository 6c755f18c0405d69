"""The lab model: what a lab is, made from its typed parameters.

* :mod:`reglab.model.lab`: :class:`~reglab.model.lab.Lab`, a lab's composition;
* :mod:`reglab.model.parameters`, :mod:`reglab.model.ports`: its typed parameters and named ports;
* :mod:`reglab.model.scenario`, :mod:`reglab.model.spec`: scenarios, episodes, metrics and specs;
* :mod:`reglab.model.lti_plant`: labs whose plant is a python-control model;
* :mod:`reglab.model.linearity`: the linear-vs-nonlinear scenario of any MuJoCo lab;
* :mod:`reglab.model.registry`: the labs reglab knows, by name;
* :mod:`reglab.model.assets`, :mod:`reglab.model.plugins`, :mod:`reglab.model.physics`: the MJCF files,
  reglab's C plugins and dm_control's named access to a model.
"""
