"""roachevo.cli"""
