"""Stage 5: rendering with Mitsuba 3 on the CPU: variant choice, scene templates, cameras, the
scene built once and updated per frame, layouts. Modules import Mitsuba only when used."""
