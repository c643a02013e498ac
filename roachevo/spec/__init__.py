"""roachevo.spec"""
