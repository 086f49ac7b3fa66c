"""Library stub"""
