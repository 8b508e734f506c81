"""Gait stability prediction (paper Sec. III-C/IV): features, the FC1+FC2+LSTM model, inference, the alarm.

Modules: ``features`` (per-frame features and their standardisation), ``model`` (the torch networks, for
training and the optional torch inference modes), ``ring_lstm`` (the numpy LSTM the node runs), ``inference``
(windowed / streaming predictors), ``artifact`` (the checksummed model bundle), ``alarm`` (the node's
decision rules: freshness, warm-up, threshold and hysteresis), ``config`` (parameters), ``visual`` (markers).
The labels' geometry is :mod:`gaitstab_ros.gait.margins`; datasets, training, experiments, baselines and
reports are in :mod:`gaitstab_ros.lab.stability`; nothing here imports them.
"""
