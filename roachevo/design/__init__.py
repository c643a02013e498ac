"""roachevo.design"""
