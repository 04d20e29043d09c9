"""The renderers of the error budget's chain, below the budget and above the scenes:

- :mod:`.factors`: the physical corrections of the lecture's equation, one cause each;
- :mod:`.shading`, :mod:`.environment`, :mod:`.conventions`, :mod:`.evaluator`: the
  standalone Dr.Jit evaluator :func:`~phongvsphys.render.evaluator.shade`;
- :mod:`.gbuffer`: the primary rays Mitsuba traces, and shadow rays;
- :mod:`.scene_inputs`: a Mitsuba scene's lights and materials as the evaluator takes them;
- :mod:`.lecture`: the lecture's model rendered on a Mitsuba scene
  (:class:`~phongvsphys.render.lecture.LectureRenderer`, :func:`~phongvsphys.render.lecture.render_hack`).
"""
