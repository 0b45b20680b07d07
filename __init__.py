# Extension root: Blender imports this file; the add-on itself lives in source_phong_addon/.
from .source_phong_addon import register, unregister  # noqa: F401
