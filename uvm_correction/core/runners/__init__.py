"""The runners that put the blocks together: scenarios, the offline simulator, the envelope,
metrics and the scene drawn from them. May import every other block.
"""
