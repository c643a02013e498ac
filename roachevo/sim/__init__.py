"""roachevo.sim"""
